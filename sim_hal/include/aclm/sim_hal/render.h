#pragma once
// Offscreen rendering of a scene to PNG, headless, through OSMesa (Mesa's software
// renderer; no display, no GPU). Setup/tool code: allocates, takes ~0.1–1 s per frame.

#include <string>

#include <mujoco/mujoco.h>

namespace aclm::sim_hal {

struct RenderOptions {
  int width = 1280;              // ≤ the model's visual/global offwidth (scene: 1280)
  int height = 720;              // ≤ offheight (scene: 720)
  double azimuth = 135.0;        // deg
  double elevation = -25.0;      // deg
  double distance = 0.0;         // m; 0 = fit the scene's bodies
  bool auto_lookat = true;       // look at the mean of the free bodies' positions
  double lookat[3] = {0.0, 0.0, 0.5};
};

// True when this build has a working offscreen back end (OSMesa found at configure time).
bool OffscreenRenderingAvailable() noexcept;

// Renders the current state of d (mj_forward is called) and writes an RGB PNG.
bool RenderToPng(const mjModel* m, mjData* d, const RenderOptions& opt, const std::string& path,
                 std::string* error);

// Writes 8-bit RGB pixels, rows top to bottom, as PNG (zlib-compressed when zlib was found,
// stored blocks otherwise).
bool WritePng(const std::string& path, const unsigned char* rgb, int width, int height,
              std::string* error);

}  // namespace aclm::sim_hal
