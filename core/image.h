// softmarch/core/image.h — a float image, rows stored top to bottom, channels interleaved.
#pragma once

#include <vector>

namespace softmarch {

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<float> data;  // width × height × channels, row 0 is the top row

  Image() = default;
  Image(int w, int h, int c, float fill = 0.0f)
      : width(w), height(h), channels(c), data(static_cast<std::size_t>(w) * h * c, fill) {}
  float& at(int x, int y, int c = 0) { return data[(static_cast<std::size_t>(y) * width + x) * channels + c]; }
  float at(int x, int y, int c = 0) const {
    return data[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
};

}  // namespace softmarch
