// The header walk of an OpenEXR file (the OpenEXR file layout: magic 20000630, the version field
// with its multipart flag, then per part attributes as name\0 type\0 int32 size, value; an empty
// name ends a header, an empty header ends the list of a multipart file).
#include "exr_header_check.h"

#include <cstdint>
#include <fstream>

#include "meshcolors/meshcolors.h"

namespace meshcolors {

namespace {

// A NUL-terminated name of at most 255 characters (OpenEXR's long-name limit); false where the
// file ends or the name runs longer (left to OpenImageIO to report).
bool read_name(std::ifstream& in, std::string* out) {
  out->clear();
  for (int n = 0; n < 256; ++n) {
    const int c = in.get();
    if (c == std::char_traits<char>::eof()) return false;
    if (c == 0) return true;
    out->push_back(char(c));
  }
  return false;
}

}  // namespace

void check_exr_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return;
  in.seekg(0, std::ios::end);
  const int64_t file_size = int64_t(in.tellg());
  in.seekg(0);
  unsigned char head[8];
  if (file_size < 8 || !in.read(reinterpret_cast<char*>(head), 8)) return;
  if (!(head[0] == 0x76 && head[1] == 0x2f && head[2] == 0x31 && head[3] == 0x01)) return;
  const bool multipart = (head[5] & 0x10) != 0;  // bit 12 of the version field
  std::string name, type;
  for (;;) {
    for (;;) {
      if (!read_name(in, &name)) return;
      if (name.empty()) break;  // the end of this part's header
      if (!read_name(in, &type)) return;
      unsigned char b[4];
      if (!in.read(reinterpret_cast<char*>(b), 4)) return;
      const int32_t size = int32_t(uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24);
      const int64_t rest = file_size - int64_t(in.tellg());
      if (size < 0 || int64_t(size) > rest)
        throw IOError("cannot read image '" + path + "': damaged OpenEXR header: attribute '" + name + "' (" + type +
                      ") declares " + std::to_string(size) + " bytes, but only " + std::to_string(rest) +
                      " follow in the file");
      in.seekg(size, std::ios::cur);
    }
    if (!multipart) return;
    const int next = in.peek();
    if (next == 0 || next == std::char_traits<char>::eof()) return;  // the end of the header list
  }
}

}  // namespace meshcolors
