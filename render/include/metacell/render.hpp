// metacell/render.hpp — ZSweep volume rendering of meta-cells (not built yet; see issue 6).
#pragma once
