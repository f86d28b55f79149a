// Shared by the render tests: the item-1 error bound and the synthetic mesh's transfer function.
#pragma once

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "metacell/render.hpp"

namespace metacell::testing {

// Issue 6, item 1: RMSE <= 0.5/255 per channel and no value off by more than 4/255.
inline render::ImageDifference expect_close(const render::Image& a, const render::Image& ref, const std::string& what) {
  const render::ImageDifference d = render::compare_images(a, ref);
  std::printf("%s: rmse %.3g %.3g %.3g /255, max %.3g %.3g %.3g /255\n", what.c_str(), d.rmse[0] * 255,
              d.rmse[1] * 255, d.rmse[2] * 255, d.max_abs[0] * 255, d.max_abs[1] * 255, d.max_abs[2] * 255);
  for (int c = 0; c < 3; ++c) {
    EXPECT_LE(d.rmse[c], 0.5 / 255) << what << " channel " << c;
    EXPECT_LE(d.max_abs[c], 4.0 / 255) << what << " channel " << c;
  }
  return d;
}

// Radius over [-1,1]^3 is 0..sqrt(3): several opacity pieces, colour varying.
inline render::TransferFunction radius_test_tf() {
  render::TransferFunction tf;
  tf.color_x = {0, 0.8, 1.7};
  tf.color = {render::Vec3{0.1, 0.2, 0.9}, render::Vec3{0.9, 0.9, 0.9}, render::Vec3{0.9, 0.1, 0.1}};
  tf.opacity_x = {0, 0.6, 0.9, 1.3, 1.7};
  tf.opacity = {0.2, 2.5, 0.1, 1.5, 0.4};
  return tf;
}

}  // namespace metacell::testing
