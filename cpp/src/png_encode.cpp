// 8-bit RGBA PNG (W3C PNG Specification, 2nd ed.) with its own deflate encoder (RFC 1951):
// per band of rows one dynamic-Huffman block of literals and runs (a length at distance 1, as
// zlib's Z_RLE strategy finds), bands encoded independently in parallel and joined as pigz does
// (each non-final band ends in an empty stored block, on a byte boundary, so the streams
// concatenate; Adler-32 combined over the bands). zlib only gives the checksums.
#include "png_encode.h"

#if MESHCOLORS_HAVE_OIIO
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "meshcolors/meshcolors.h"
#include "parallel.h"

namespace meshcolors {

namespace {

// LSB-first bit writer (deflate's bit order) into a buffer sized by the caller (no bounds
// checks in the loop: the caller reserves the worst case and 8 bytes more). Every put stores the
// 8 bytes of the buffer and keeps the bits of a partial byte (fewer than 8): no branch on the
// fill (the flush at 32 bits was a mispredicted branch every few literals).
struct BitWriter {
  unsigned char* p;
  uint64_t buf = 0;
  int n = 0;
  explicit BitWriter(unsigned char* out) : p(out) {}
  void put(uint32_t bits, int len) {  // len <= 32
    buf |= uint64_t(bits) << n;
    n += len;
    std::memcpy(p, &buf, 8);  // little-endian (x86-64, aarch64)
    p += n >> 3;
    buf >>= (n & ~7);
    n &= 7;
  }
  void align() {  // pad to a byte boundary and flush
    if (n > 0) *p++ = uint8_t(buf);
    buf = 0;
    n = 0;
  }
};
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "BitWriter stores its buffer little-endian");

// Huffman code lengths (<= max_len) for symbol frequencies: the optimal code (two-queue merge of
// the sorted leaves), made shallower by halving the frequencies (keeping them >= 1) until it
// fits. Symbols of frequency 0 get length 0; at least two symbols get a length (a deflate tree
// with one code is incomplete).
std::vector<uint8_t> code_lengths(std::vector<uint64_t> freq, int max_len) {
  const size_t n = freq.size();
  int used = 0;
  for (size_t k = 0; k < n && used < 2; ++k) used += freq[k] > 0;
  for (size_t k = 0; used < 2 && k < n; ++k)
    if (freq[k] == 0) freq[k] = 1, ++used;
  std::vector<uint8_t> len(n, 0);
  for (;;) {
    std::vector<uint32_t> leaves;
    for (size_t k = 0; k < n; ++k)
      if (freq[k]) leaves.push_back(uint32_t(k));
    std::stable_sort(leaves.begin(), leaves.end(), [&](uint32_t a, uint32_t b) { return freq[a] < freq[b]; });
    const size_t m = leaves.size();
    // nodes 0..m-1 leaves (sorted), m.. internal; parent links, depth from the root down
    std::vector<uint64_t> w(2 * m);
    std::vector<uint32_t> parent(2 * m, 0);
    for (size_t k = 0; k < m; ++k) w[k] = freq[leaves[k]];
    size_t li = 0, ii = m, next = m;
    auto take = [&]() { return (li < m && (ii >= next || w[li] <= w[ii])) ? li++ : ii++; };
    while (next < 2 * m - 1) {
      const size_t a = take(), b = take();
      w[next] = w[a] + w[b];
      parent[a] = parent[b] = uint32_t(next);
      ++next;
    }
    std::vector<int> depth(2 * m, 0);
    int deepest = 0;
    for (size_t k = 2 * m - 2; k-- > 0;) {
      depth[k] = depth[parent[k]] + 1;
      if (k < m) deepest = std::max(deepest, depth[k]);
    }
    if (deepest <= max_len) {
      for (size_t k = 0; k < m; ++k) len[leaves[k]] = uint8_t(depth[k]);
      return len;
    }
    for (auto& f : freq)
      if (f) f = (f >> 1) | 1;
  }
}

// Canonical codes (RFC 1951 3.2.2), bit-reversed for the LSB-first writer.
std::vector<uint32_t> canonical_codes(const std::vector<uint8_t>& len) {
  int bl_count[16] = {0}, next_code[16] = {0};
  for (uint8_t l : len) bl_count[l]++;
  bl_count[0] = 0;
  for (int bits = 1, code = 0; bits < 16; ++bits) {
    code = (code + bl_count[bits - 1]) << 1;
    next_code[bits] = code;
  }
  std::vector<uint32_t> codes(len.size(), 0);
  for (size_t k = 0; k < len.size(); ++k) {
    if (!len[k]) continue;
    uint32_t c = uint32_t(next_code[len[k]]++), r = 0;
    for (int b = 0; b < len[k]; ++b) r |= ((c >> b) & 1u) << (len[k] - 1 - b);
    codes[k] = r;
  }
  return codes;
}

// Deflate's length codes 257..285: base length and extra bits.
constexpr uint16_t kLenBase[29] = {3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31,
                                   35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
constexpr uint8_t kLenExtra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2,
                                   3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};

// A run shorter than this stays literals: on noise a short match costs more bits than it saves.
constexpr size_t kMinRun = 8;

// Walks the tokens of raw: literals, and for a byte repeated at least kMinRun times after its
// first copy, matches of length <= 258 at distance 1. lits(p, count) (a span of literals) and
// run(length) are called in order. The tokens are those of the maximal runs of equal bytes: a run
// of kMinRun + 1 or more bytes is its first byte, matches of its repeats and the literals of a
// remainder under 3; shorter runs are literals. Such a run holds kMinRun + 1 equal bytes at its
// start, which an 8-byte word compare finds: raw[k..k+8] all equal is word(k) == word(k + 1),
// and where they differ, no window up to the last differing byte can be all equal (noise is
// skipped 8 bytes a step; the byte loop before was most of the encoder's time).
template <class Lits, class Run>
void tokens(const unsigned char* raw, size_t n, Lits lits, Run run) {
  static_assert(kMinRun == 8, "the word compare finds runs of 9 equal bytes");
  size_t i = 0;  // the start of a run of equal bytes (maximal to the left)
  size_t k = 0;  // no long run starts in [i, k)
  while (k + 9 <= n) {
    uint64_t a, b;
    std::memcpy(&a, raw + k, 8);
    std::memcpy(&b, raw + k + 1, 8);
    const uint64_t x = a ^ b;  // byte m zero: raw[k + m] == raw[k + m + 1]
    if (x != 0) {
      k += size_t(63 - __builtin_clzll(x)) / 8 + 1;  // past the last differing pair
      continue;
    }
    // a long run from k (raw[k - 1] != raw[k] where k > i: the window at k - 1 was not equal)
    if (k > i) lits(raw + i, k - i);
    size_t j = k + 9;
    while (j < n && raw[j] == raw[k]) ++j;
    lits(raw + k, 1);
    size_t rep = j - k - 1;
    while (rep >= 3) {
      const size_t l = std::min<size_t>(rep, 258);
      run(l);
      rep -= l;
    }
    for (; rep; --rep) lits(raw + k, 1);
    i = k = j;
  }
  if (n > i) lits(raw + i, n - i);  // no window of 9 equal bytes starts here
}

int length_code(size_t l) {  // index into kLenBase of a length 3..258
  int c = 28;
  while (kLenBase[c] > l) --c;
  return c;
}

// One band's raw bytes as a dynamic-Huffman deflate block (RFC 1951 3.2.7), BFINAL as `last`;
// a non-final block is followed by an empty stored block (byte aligned, like Z_SYNC_FLUSH).
void deflate_band(const unsigned char* raw, size_t n, bool last, std::vector<unsigned char>& out) {
  std::vector<uint64_t> lf(286, 0);
  tokens(raw, n, [&](const unsigned char* p, size_t m) { for (size_t k = 0; k < m; ++k) lf[p[k]]++; },
         [&](size_t l) { lf[257 + length_code(l)]++; });
  lf[256] = 1;
  const std::vector<uint8_t> ll = code_lengths(lf, 15);
  const std::vector<uint32_t> lc = canonical_codes(ll);
  size_t hlit = 286;
  while (hlit > 257 && ll[hlit - 1] == 0) --hlit;
  const std::vector<uint8_t> dl = {1, 1};  // distance codes 0 (distance 1) and 1: a complete code
  // the code lengths, literal/length then distance, as code-length symbols 0..15 (no repeats)
  std::vector<uint8_t> seq(ll.begin(), ll.begin() + hlit);
  seq.insert(seq.end(), dl.begin(), dl.end());
  std::vector<uint64_t> cf(19, 0);
  for (uint8_t v : seq) cf[v]++;
  const std::vector<uint8_t> cl = code_lengths(cf, 7);
  const std::vector<uint32_t> cc = canonical_codes(cl);
  static const uint8_t order[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
  int hclen = 19;
  while (hclen > 4 && cl[order[hclen - 1]] == 0) --hclen;
  const size_t start = out.size();
  out.resize(start + n * 2 + 4096);  // literals <= 15 bits each, plus the header and the flush
  BitWriter w(out.data() + start);
  w.put(last ? 1 : 0, 1);
  w.put(2, 2);  // dynamic Huffman
  w.put(uint32_t(hlit - 257), 5);
  w.put(uint32_t(dl.size() - 1), 5);
  w.put(uint32_t(hclen - 4), 4);
  for (int k = 0; k < hclen; ++k) w.put(cl[order[k]], 3);
  for (uint8_t v : seq) w.put(cc[v], cl[v]);
  const uint32_t dist0 = canonical_codes(dl)[0];
  // literals two at a time (two codes of <= 15 bits: one put, half the serial bit-count chain)
  tokens(raw, n, [&](const unsigned char* p, size_t m) {
           size_t k = 0;
           for (; k + 2 <= m; k += 2) {
             const unsigned a = p[k], b = p[k + 1];
             w.put(lc[a] | (lc[b] << ll[a]), ll[a] + ll[b]);
           }
           if (k < m) w.put(lc[p[k]], ll[p[k]]);
         },
         [&](size_t l) {
           const int c = length_code(l);
           w.put(lc[257 + c], ll[257 + c]);
           if (kLenExtra[c]) w.put(uint32_t(l - kLenBase[c]), kLenExtra[c]);
           w.put(dist0, dl[0]);  // distance 1: code 0, no extra bits
         });
  w.put(lc[256], ll[256]);
  if (!last) {
    w.put(0, 3);  // an empty stored block: BFINAL 0, BTYPE 00, then LEN 0, NLEN 0xFFFF
    w.align();
    const unsigned char st[4] = {0, 0, 0xff, 0xff};
    std::memcpy(w.p, st, 4);
    w.p += 4;
  } else {
    w.align();
  }
  out.resize(size_t(w.p - out.data()));
}

}  // namespace

size_t FileBytes::size() const {
  size_t n = 0;
  for (const auto& p : pieces) n += p.second;
  return n;
}

FileBytes encode_png_rows(int W, int H, int threads, const PngRows& rows) {
  if (W <= 0 || H <= 0) throw Error("encode_png_rgba8: empty image");
  const size_t stride = size_t(W) * 4, row = stride + 1;
  // About 1 MiB of raw rows per band: enough for zlib's window, many bands for the threads.
  const size_t band_rows = std::max<size_t>(1, (size_t(1) << 20) / row);
  const size_t bands = (size_t(H) + band_rows - 1) / band_rows;
  FileBytes file;
  file.bytes.resize(bands + 1);  // the bands' deflate streams, then the chunks' framing
  std::vector<uLong> adler(bands), length(bands);
  parallel_for(bands, 1, threads, [&](size_t b0, size_t b1) {
    std::vector<unsigned char> raw;
    std::vector<uint8_t> scratch(2 * stride);  // the row above and this one, where composed
    for (size_t b = b0; b < b1; ++b) {
      const size_t y0 = b * band_rows, y1 = std::min<size_t>(H, y0 + band_rows);
      raw.resize((y1 - y0) * row);
      const uint8_t* p = y0 == 0 ? nullptr : rows(int(y0 - 1), scratch.data());
      for (size_t y = y0; y < y1; ++y) {  // filter Up (2): the byte minus the one above
        unsigned char* d = &raw[(y - y0) * row];
        // this row into the scratch half the row above does not use
        uint8_t* free_half = p == scratch.data() ? scratch.data() + stride : scratch.data();
        const uint8_t* s = rows(int(y), free_half);
        d[0] = 2;
        if (y == 0) {
          std::memcpy(d + 1, s, stride);
        } else {
          // the length in a local: through the capture it was reloaded per byte (a char store may
          // alias it), which kept the loop from vectorizing (a tenth of the encoder's time)
          const size_t m = stride;
          unsigned char* __restrict out = d + 1;
          for (size_t x = 0; x < m; ++x) out[x] = uint8_t(s[x] - p[x]);
        }
        p = s;
      }
      deflate_band(raw.data(), raw.size(), b + 1 == bands, file.bytes[b]);
      adler[b] = adler32(adler32(0L, Z_NULL, 0), raw.data(), uInt(raw.size()));
      length[b] = uLong(raw.size());
    }
  });
  // The zlib stream: header, the bands, Adler-32; in IDAT chunks of at most 2^30 bytes (chunk
  // lengths are 31-bit), each framed by its length and type and followed by its CRC.
  uLong a = adler32(0L, Z_NULL, 0);
  for (size_t b = 0; b < bands; ++b) a = adler32_combine(a, adler[b], z_off_t(length[b]));
  static const unsigned char zheader[2] = {0x78, 0x01};  // deflate, 32K window, fastest
  const unsigned char trailer[4] = {uint8_t(a >> 24), uint8_t(a >> 16), uint8_t(a >> 8), uint8_t(a)};
  std::vector<std::pair<const unsigned char*, size_t>> stream = {{zheader, 2}};
  for (size_t b = 0; b < bands; ++b) stream.push_back({file.bytes[b].data(), file.bytes[b].size()});
  stream.push_back({trailer, 4});
  std::vector<unsigned char>& framing = file.bytes[bands];
  size_t total = 0;
  for (const auto& p : stream) total += p.second;
  const size_t kChunk = size_t(1) << 30, chunks = std::max<size_t>(1, (total + kChunk - 1) / kChunk);
  // the pieces in order: bytes copied into `framing` (an offset: it grows) or a band's own
  struct Item {
    bool in_framing;
    size_t offset;
    const unsigned char* ptr;
    size_t n;
  };
  std::vector<Item> items;
  auto put = [&](const unsigned char* p, size_t n) {
    items.push_back({true, framing.size(), nullptr, n});
    framing.insert(framing.end(), p, p + n);
  };
  auto put_be32 = [&](uint32_t v) {
    const unsigned char b[4] = {uint8_t(v >> 24), uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)};
    put(b, 4);
  };
  auto chunk = [&](const char* type, const unsigned char* p, size_t n) {  // a whole small chunk
    put_be32(uint32_t(n));
    put(reinterpret_cast<const unsigned char*>(type), 4);
    if (n) put(p, n);
    uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const unsigned char*>(type), 4);
    if (n) crc = crc32(crc, p, uInt(n));
    put_be32(uint32_t(crc));
  };
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  put(sig, 8);
  const unsigned char ihdr[13] = {uint8_t(W >> 24), uint8_t(W >> 16), uint8_t(W >> 8), uint8_t(W),
                                  uint8_t(H >> 24), uint8_t(H >> 16), uint8_t(H >> 8), uint8_t(H),
                                  8, 6, 0, 0, 0};
  chunk("IHDR", ihdr, 13);
  const unsigned char perceptual = 0;
  chunk("sRGB", &perceptual, 1);
  size_t piece = 0, within = 0;  // where the stream is
  for (size_t c = 0; c < chunks; ++c) {
    const size_t n = std::min(kChunk, total - c * kChunk);
    put_be32(uint32_t(n));
    put(reinterpret_cast<const unsigned char*>("IDAT"), 4);
    uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const unsigned char*>("IDAT"), 4);
    for (size_t left = n; left > 0;) {
      const auto& p = stream[piece];
      const size_t m = std::min(left, p.second - within);
      if (p.first == zheader || p.first == trailer) put(p.first + within, m);  // copied: they are small
      else items.push_back({false, 0, p.first + within, m});
      for (size_t k = 0; k < m;) {  // crc32 takes uInt lengths: in pieces
        const size_t q = std::min<size_t>(m - k, size_t(1) << 30);
        crc = crc32(crc, p.first + within + k, uInt(q));
        k += q;
      }
      left -= m, within += m;
      if (within == p.second) ++piece, within = 0;
    }
    put_be32(uint32_t(crc));
  }
  chunk("IEND", nullptr, 0);
  for (const Item& it : items) file.pieces.push_back({it.in_framing ? framing.data() + it.offset : it.ptr, it.n});
  return file;
}

std::vector<unsigned char> encode_png_rgba8(const uint8_t* rgba, int W, int H, int threads) {
  const size_t stride = size_t(W) * 4;
  const FileBytes f = encode_png_rows(W, H, threads, [&](int y, uint8_t*) { return rgba + size_t(y) * stride; });
  std::vector<unsigned char> out;
  out.reserve(f.size());
  for (const auto& p : f.pieces) out.insert(out.end(), p.first, p.first + p.second);
  return out;
}

}  // namespace meshcolors
#endif  // MESHCOLORS_HAVE_OIIO
