// `metacell compare A B [--json] [--max-rmse X]`: how far apart two images (PNG or PFM) are.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "metacell/render.hpp"

namespace metacell::tools {
namespace {

nlohmann::json difference_json(const render::ImageDifference& d, int width, int height) {
  nlohmann::json j;
  j["size"] = {width, height};
  for (int c = 0; c < 3; ++c) {
    j["rmse"].push_back(d.rmse[c]);
    j["rmse_255"].push_back(d.rmse[c] * 255);
    j["max_abs"].push_back(d.max_abs[c]);
    j["max_abs_255"].push_back(d.max_abs[c] * 255);
  }
  j["rmse_all"] = d.rmse_all;
  j["psnr_db"] = std::isfinite(d.psnr) ? nlohmann::json(d.psnr) : nlohmann::json("inf");
  return j;
}

void print_difference(const render::ImageDifference& d, int width, int height) {
  std::printf("size      %dx%d\n", width, height);
  std::printf("rmse      R %.6g  G %.6g  B %.6g  (x255: %.4g %.4g %.4g)\n", d.rmse[0], d.rmse[1], d.rmse[2],
              d.rmse[0] * 255, d.rmse[1] * 255, d.rmse[2] * 255);
  std::printf("max abs   R %.6g  G %.6g  B %.6g  (x255: %.4g %.4g %.4g)\n", d.max_abs[0], d.max_abs[1], d.max_abs[2],
              d.max_abs[0] * 255, d.max_abs[1] * 255, d.max_abs[2] * 255);
  if (std::isfinite(d.psnr)) std::printf("psnr      %.3f dB\n", d.psnr);
  else std::printf("psnr      inf (identical)\n");
}

}  // namespace

void add_compare(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("compare", "RMSE, max abs error and PSNR between two images (PNG or PFM)");
  auto a = std::make_shared<std::string>(), b = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto max_rmse = std::make_shared<double>(-1);
  cmd->add_option("A", *a, "first image")->required();
  cmd->add_option("B", *b, "second image")->required();
  cmd->add_flag("--json", *json, "print JSON for scripts");
  cmd->add_option("--max-rmse", *max_rmse, "exit 1 when any channel's RMSE exceeds this (in 1/255 units)");
  cmd->callback([=, &exit_code] {
    try {
      const render::Image ia = render::read_image(*a), ib = render::read_image(*b);
      const render::ImageDifference d = render::compare_images(ia, ib);
      if (*json) std::cout << difference_json(d, ia.width, ia.height).dump(2) << "\n";
      else print_difference(d, ia.width, ia.height);
      const double worst = std::max({d.rmse[0], d.rmse[1], d.rmse[2]}) * 255;
      exit_code = *max_rmse >= 0 && worst > *max_rmse ? 1 : 0;
    } catch (const std::exception& e) {
      std::cerr << "metacell compare: " << e.what() << "\n";
      exit_code = 2;
    }
  });
}

}  // namespace metacell::tools
