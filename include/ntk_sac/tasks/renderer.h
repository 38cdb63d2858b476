// Headless offscreen rendering of a MuJoCo model through EGL (Mesa's llvmpipe without a GPU).
//
// Fast defaults, because at 84x84 on software GL the costly features dominate (ros.md): no shadows
// (and no shadow map allocated), no reflections, no MSAA (offsamples 0), no fog; skybox on.
// The offscreen buffer is made exactly the image size (the model's visual/global offwidth and
// offheight are overridden while the context is created). Unless LP_NUM_THREADS is already set it
// is set to 0 (single-threaded llvmpipe: fastest at this size, and leaves the other core to
// training). The EGL display is opened once per process: the first device that initialises among
// eglQueryDevicesEXT's list (NTK_SAC_EGL_DEVICE=<index> picks one), else Mesa's surfaceless
// platform, else the default display. Each Renderer has its own GL context, made current on its
// thread at every render() call, so several renderers can coexist; one renderer is not thread-safe.
#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <vector>

#include "ntk_sac/tasks/image.h"

namespace ntk_sac::tasks {

struct RenderOptions {
  int width = 84;
  int height = 84;
  bool shadows = false;
  bool reflections = false;
  bool skybox = true;
  int msaa_samples = 0;  ///< visual/quality offsamples used for the offscreen buffer
  int max_geoms = 1000;  ///< scene capacity
};

class Renderer {
 public:
  /// Creates the GL context for `model` (hundreds of ms on llvmpipe: create once and keep).
  /// Throws std::runtime_error if EGL or the MuJoCo context cannot be created.
  Renderer(const mjModel* model, const RenderOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Renders `data` from fixed camera `camera_id` (-1: MuJoCo's default free camera) into `rgb`
  /// (height * width * 3 bytes, rows top-down). Allocates nothing.
  void render(mjData* data, int camera_id, std::uint8_t* rgb);
  void render(mjData* data, int camera_id, Image* image);

  int width() const { return options_.width; }
  int height() const { return options_.height; }
  const RenderOptions& options() const { return options_; }

 private:
  void make_current();

  const mjModel* model_;
  RenderOptions options_;
  void* egl_context_ = nullptr;
  mjvScene scene_;
  mjvCamera camera_;
  mjvOption option_;
  mjrContext context_;
  std::vector<std::uint8_t> bottom_up_;
};

}  // namespace ntk_sac::tasks
