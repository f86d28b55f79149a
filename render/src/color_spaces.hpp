// color_spaces.hpp — colour interpolation spaces of ParaView presets (internal).
#pragma once

#include <vector>

#include "metacell/render.hpp"

namespace metacell::render::detail {

enum class ColorSpace { rgb, hsv, lab, diverging };

// VTK's interpolation between two RGB colours at weight w in [0, 1].
Vec3 mix_colors(ColorSpace space, const Vec3& a, const Vec3& b, double w);
// Replaces each interval by `steps` RGB-linear pieces following `space` (no-op for RGB).
void resample_colors(ColorSpace space, std::vector<double>& xs, std::vector<Vec3>& colors, int steps);

}  // namespace metacell::render::detail
