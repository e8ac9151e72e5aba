// PNG through libpng, encoded in memory and written atomically.
#include <png.h>

#include <cmath>
#include <csetjmp>
#include <cstring>

#include "core/error.h"
#include "core/io/formats.h"
#include "core/io/text_reader.h"

namespace softmarch::io {
namespace {

int color_type(int channels) {
  switch (channels) {
    case 1: return PNG_COLOR_TYPE_GRAY;
    case 2: return PNG_COLOR_TYPE_GRAY_ALPHA;
    case 3: return PNG_COLOR_TYPE_RGB;
    case 4: return PNG_COLOR_TYPE_RGBA;
    default: return -1;
  }
}

struct ReadBuffer {
  const std::string* bytes;
  std::size_t pos;
};

void read_cb(png_structp png, png_bytep out, png_size_t n) {
  auto* buf = static_cast<ReadBuffer*>(png_get_io_ptr(png));
  if (buf->pos + n > buf->bytes->size()) png_error(png, "truncated file");
  std::memcpy(out, buf->bytes->data() + buf->pos, n);
  buf->pos += n;
}

void write_cb(png_structp png, png_bytep data, png_size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), n);
}
void flush_cb(png_structp) {}
void error_cb(png_structp png, png_const_charp msg) {
  auto* err = static_cast<std::string*>(png_get_error_ptr(png));
  *err = msg;
  png_longjmp(png, 1);
}
void warning_cb(png_structp, png_const_charp) {}

}  // namespace

void write_png(const std::string& path, const Image& image) {
  const int ct = color_type(image.channels);
  if (ct < 0 || image.width <= 0 || image.height <= 0)
    throw InputError(path, 0, "cannot write a " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                                  " image with " + std::to_string(image.channels) + " channels as PNG");
  std::vector<png_byte> rows(image.data.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const float v = image.data[i];
    const float c = std::isnan(v) ? 0.0f : std::fmin(1.0f, std::fmax(0.0f, v));
    rows[i] = static_cast<png_byte>(std::lround(c * 255.0f));
  }
  std::string bytes, err;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &err, error_cb, warning_cb);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw InputError(path, 0, "PNG encoding failed: " + err);
  }
  png_set_write_fn(png, &bytes, write_cb, flush_cb);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width), static_cast<png_uint_32>(image.height), 8, ct,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  const std::size_t stride = static_cast<std::size_t>(image.width) * image.channels;
  for (int y = 0; y < image.height; ++y) png_write_row(png, rows.data() + stride * y);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  write_file_atomic(path, bytes);
}

Image read_png(const std::string& path) {
  const std::string bytes = read_file(path);
  if (bytes.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) != 0)
    throw InputError(path, 0, "not a PNG file (bad signature)");
  std::string err;
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &err, error_cb, warning_cb);
  png_infop info = png_create_info_struct(png);
  Image img;
  ReadBuffer buf{&bytes, 0};
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw InputError(path, 0, "bad PNG: " + err);
  }
  png_set_read_fn(png, &buf, read_cb);
  png_set_user_limits(png, 1u << 15, 1u << 15);
  png_read_info(png, info);
  png_set_strip_16(png);
  png_set_packing(png);
  png_set_expand(png);  // palette → RGB, low-bit grey → 8-bit, tRNS → alpha
  png_read_update_info(png, info);
  img.width = static_cast<int>(png_get_image_width(png, info));
  img.height = static_cast<int>(png_get_image_height(png, info));
  img.channels = png_get_channels(png, info);
  std::vector<png_byte> row(png_get_rowbytes(png, info));
  img.data.resize(static_cast<std::size_t>(img.width) * img.height * img.channels);
  for (int y = 0; y < img.height; ++y) {
    png_read_row(png, row.data(), nullptr);
    for (std::size_t i = 0; i < static_cast<std::size_t>(img.width) * img.channels; ++i)
      img.data[static_cast<std::size_t>(y) * img.width * img.channels + i] = static_cast<float>(row[i]) / 255.0f;
  }
  png_destroy_read_struct(&png, &info, nullptr);
  return img;
}

}  // namespace softmarch::io
