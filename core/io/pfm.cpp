// PFM: "PF" (3 channels) or "Pf" (1 channel), then "W H", then the scale (negative = little
// endian), each on its own line; then W×H float pixels, the bottom row first.
#include <bit>
#include <cstring>
#include <sstream>

#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace softmarch::io {

void write_pfm(const std::string& path, const Image& image) {
  if ((image.channels != 1 && image.channels != 3) || image.width <= 0 || image.height <= 0)
    throw InputError(path, 0, "PFM holds 1 or 3 channels, got " + std::to_string(image.channels));
  static_assert(std::endian::native == std::endian::little, "PFM writer assumes a little-endian host");
  std::string out = (image.channels == 3 ? "PF\n" : "Pf\n") + std::to_string(image.width) + " " +
                    std::to_string(image.height) + "\n-1.0\n";
  const std::size_t stride = static_cast<std::size_t>(image.width) * image.channels;
  for (int y = image.height - 1; y >= 0; --y)
    out.append(reinterpret_cast<const char*>(image.data.data() + stride * y), stride * sizeof(float));
  write_file_atomic(path, out);
}

Image read_pfm(const std::string& path) {
  const std::string bytes = read_file(path);
  std::size_t pos = 0, line = 0;
  auto header_line = [&](const char* what) {
    const std::size_t end = bytes.find('\n', pos);
    ++line;
    if (end == std::string::npos) throw InputError(path, line, std::string("truncated header: expected ") + what);
    std::string s = bytes.substr(pos, end - pos);
    pos = end + 1;
    return s;
  };
  const std::string magic = header_line("'PF' or 'Pf'");
  int channels = 0;
  if (magic == "PF") channels = 3;
  else if (magic == "Pf") channels = 1;
  else throw InputError(path, 1, "expected 'PF' or 'Pf', got '" + magic.substr(0, 16) + "'");
  std::istringstream dims(header_line("'width height'"));
  long long w = 0, h = 0;
  std::string extra;
  if (!(dims >> w >> h) || (dims >> extra) || w <= 0 || h <= 0 || w > (1 << 15) || h > (1 << 15))
    throw InputError(path, 2, "expected 'width height' with both between 1 and 32768");
  const std::string scale_s = header_line("the scale");
  double scale = 0.0;
  try {
    std::size_t used = 0;
    scale = std::stod(scale_s, &used);
    if (used == 0 || scale == 0.0) throw std::invalid_argument("zero");
  } catch (const std::exception&) {
    throw InputError(path, 3, "expected a non-zero scale, got '" + scale_s.substr(0, 32) + "'");
  }
  const std::size_t count = static_cast<std::size_t>(w) * h * channels;
  if (bytes.size() - pos != count * sizeof(float))
    throw InputError(path, 0, "expected " + std::to_string(count * sizeof(float)) + " bytes of pixels, got " +
                                  std::to_string(bytes.size() - pos));
  Image img(static_cast<int>(w), static_cast<int>(h), channels);
  const bool big = scale > 0;
  const std::size_t stride = static_cast<std::size_t>(w) * channels;
  for (long long y = 0; y < h; ++y) {
    const char* src = bytes.data() + pos + (static_cast<std::size_t>(h - 1 - y) * stride) * sizeof(float);
    for (std::size_t i = 0; i < stride; ++i) {
      std::uint32_t u;
      std::memcpy(&u, src + i * sizeof(float), sizeof u);
      if (big) u = __builtin_bswap32(u);
      float f;
      std::memcpy(&f, &u, sizeof f);
      img.data[static_cast<std::size_t>(y) * stride + i] = f;
    }
  }
  return img;
}

}  // namespace softmarch::io
