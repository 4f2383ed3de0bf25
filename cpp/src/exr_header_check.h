// Internal: a check of an OpenEXR file's header before OpenImageIO opens it.
#pragma once

#include <string>

namespace meshcolors {

// Throws IOError ("cannot read image 'path': damaged OpenEXR header: ...") when `path` is an
// OpenEXR file (its magic number) whose header declares an attribute larger than the rest of the
// file; returns quietly for anything else, a file it cannot read included (OpenImageIO reports
// those). Why: OpenEXR 3.1 (Debian 12) allocates an attribute's declared size before reading it,
// so a 706-byte file declaring a 1.8 GB string made ImageInput::open take 1.9 GB and 1.5 s before
// failing (found by tests/fuzz/fuzz_image under the 2 GB limit).
void check_exr_header(const std::string& path);

}  // namespace meshcolors
