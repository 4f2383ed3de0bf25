// Internal: decoding tangent-space normal maps into object space (Image::normal_map).
//
// The decode is Cycles' Normal Map node in Tangent Space (svm_node_normal_map in
// intern/cycles/kernel/svm/normal_map.h; the same in Blender's GLSL node_normal_map): the
// tangent T, bitangent sign s and shading normal N are interpolated linearly from the face's
// corners at the shading point (not normalized), B = s cross(N, T), and
//     n = normalize(x T + y B + z N),   (x, y, z) = 2 c - 1,
// with c the filtered texel. The result is stored in the object-space encoding 0.5 n + 0.5, which
// Blender's Normal Map node in Object Space decodes as normalize(2 c - 1).
//
// Why object space and not a re-encode for the new UVs: the MeshColors UV map is a per-face atlas,
// so MikkTSpace tangents computed on it are discontinuous at every face edge, and a tangent-space
// re-encode would shade a seam at every edge. Object space is seam-free, but it does not follow
// deformation (armatures, shape keys): a deformed mesh keeps its rest-pose normals.
//
// The samplers average decoded (object-space) normals, taps and faces alike, and keep the average
// as it is, not renormalized: the average is the filter (point's per-sample mean over faces,
// area's hat average, fit's L2 optimum are all linear in the stored codes and are exactly what
// texture_error measures), a renderer renormalizes after its own interpolation anyway (the
// direction at a sample is the same either way), and a shortened average where the normals under
// a sample diverge is the filtered result rather than an error to hide.
#pragma once

#include <cmath>

#include <glm/glm.hpp>

#include "meshcolors/meshcolors.h"

namespace meshcolors {

// The tangent frame at the corners of one internal face.
struct FaceTangentFrame {
  glm::vec3 t[4], n[4];
  float sign[4] = {1, 1, 1, 1};
  uint32_t size = 3;
};

// Face f's corner frames; the mesh must have tangents (callers check has_tangents()).
inline FaceTangentFrame face_tangent_frame(const Mesh& mesh, size_t f) {
  FaceTangentFrame fr;
  fr.size = mesh.face_size(f);
  for (uint32_t k = 0; k < fr.size; ++k) {
    const size_t c = mesh.corner(f, k);
    const float* t = mesh.corner_tangents + 4 * c;
    const float* n = mesh.corner_normals + 3 * c;
    fr.t[k] = glm::vec3(t[0], t[1], t[2]);
    fr.sign[k] = t[3];
    fr.n[k] = glm::vec3(n[0], n[1], n[2]);
  }
  return fr;
}

// Decodes the tap c (premultiplied RGBA of a tangent normal map) at face coordinates (x, y)
// (triangle: b1, b2; quad: u, v) in place into the object-space encoding, premultiplied by the
// same alpha. A zero-length result (degenerate frame) stays zero, encoding 0.5 (Cycles'
// safe_normalize); a transparent tap (alpha <= 0) gives zeros.
inline void decode_tangent_normal(const FaceTangentFrame& fr, float x, float y, float c[4]) {
  float w[4];
  if (fr.size == 3) w[0] = 1 - x - y, w[1] = x, w[2] = y, w[3] = 0;
  else w[0] = (1 - x) * (1 - y), w[1] = x * (1 - y), w[2] = x * y, w[3] = (1 - x) * y;
  glm::vec3 T(0.0f), N(0.0f);
  float s = 0;
  for (uint32_t k = 0; k < fr.size; ++k) T += w[k] * fr.t[k], N += w[k] * fr.n[k], s += w[k] * fr.sign[k];
  const float a = c[3];
  if (!(a > 0)) {
    c[0] = c[1] = c[2] = 0;
    return;
  }
  const float inv = 1.0f / a;
  const glm::vec3 B = s * glm::cross(N, T);
  glm::vec3 n = (2 * c[0] * inv - 1) * T + (2 * c[1] * inv - 1) * B + (2 * c[2] * inv - 1) * N;
  const float len = glm::length(n);
  if (len > 0) n /= len;
  for (int k = 0; k < 3; ++k) c[k] = a * (0.5f * n[k] + 0.5f);
}

// No decoding: the path ordinary images take (compiles to nothing).
struct NoDecode {
  void operator()(float, float, float*) const {}
};
// Decoding with one face's frame.
struct TangentDecode {
  FaceTangentFrame frame;
  void operator()(float x, float y, float* c) const { decode_tangent_normal(frame, x, y, c); }
};

// Throws Error when an image of `images` that a face of the mesh reads is a tangent normal map
// and the mesh has no tangents (normal_map.cpp).
void check_normal_maps(const Mesh& mesh, const Image* images, size_t image_count);

}  // namespace meshcolors
