// EGL headless rendering for MuJoCo 2.2.2 (settings and their reasons are in renderer.h).
#include "ntk_sac/tasks/renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>

#include "ntk_sac/tasks/mujoco_support.h"

namespace ntk_sac::tasks {

namespace {

#ifndef EGL_PLATFORM_SURFACELESS_MESA
#define EGL_PLATFORM_SURFACELESS_MESA 0x31DD
#endif

struct EglDisplay {
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLConfig config = nullptr;
  std::string error;
};

bool initialize(EGLDisplay display) {
  EGLint major = 0, minor = 0;
  return display != EGL_NO_DISPLAY && eglInitialize(display, &major, &minor) == EGL_TRUE;
}

EGLDisplay open_display() {
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  auto platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  if (query_devices != nullptr && platform_display != nullptr) {
    EGLDeviceEXT devices[16];
    EGLint count = 0;
    if (query_devices(16, devices, &count) == EGL_TRUE && count > 0) {
      int first = 0, last = count - 1;
      if (const char* pick = std::getenv("NTK_SAC_EGL_DEVICE"); pick != nullptr && *pick) {
        first = last = std::atoi(pick);
        if (first < 0 || first >= count) {
          throw std::runtime_error("NTK_SAC_EGL_DEVICE=" + std::string(pick) + " but only " +
                                   std::to_string(count) + " EGL devices exist");
        }
      }
      for (int i = first; i <= last; ++i) {
        EGLDisplay display = platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (initialize(display)) return display;
      }
    }
  }
  if (platform_display != nullptr) {
    EGLDisplay display =
        platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (initialize(display)) return display;
  }
  EGLDisplay display = eglGetDisplay(EGL_DEFAULT_DISPLAY);
  if (initialize(display)) return display;
  return EGL_NO_DISPLAY;
}

// The process-wide display, opened on first use.
const EglDisplay& egl_display() {
  static EglDisplay egl;
  static std::once_flag once;
  std::call_once(once, [] {
    setenv("LP_NUM_THREADS", "0", /*overwrite=*/0);  // before Mesa reads it
    try {
      egl.display = open_display();
    } catch (const std::exception& e) {
      egl.error = e.what();
      return;
    }
    if (egl.display == EGL_NO_DISPLAY) {
      egl.error = "no EGL display could be initialised (error 0x" + std::to_string(eglGetError()) +
                  "); is libegl-mesa0 installed?";
      return;
    }
    // No window: pbuffer-capable configurations first, then any (a zero mask matches all).
    for (EGLint surface_type : {EGL_PBUFFER_BIT, 0}) {
      const EGLint attributes[] = {EGL_RED_SIZE,
                                   8,
                                   EGL_GREEN_SIZE,
                                   8,
                                   EGL_BLUE_SIZE,
                                   8,
                                   EGL_ALPHA_SIZE,
                                   8,
                                   EGL_DEPTH_SIZE,
                                   24,
                                   EGL_SURFACE_TYPE,
                                   surface_type,
                                   EGL_RENDERABLE_TYPE,
                                   EGL_OPENGL_BIT,
                                   EGL_NONE};
      EGLint count = 0;
      if (eglChooseConfig(egl.display, attributes, &egl.config, 1, &count) == EGL_TRUE &&
          count > 0) {
        break;
      }
      egl.config = nullptr;
    }
    if (egl.config == nullptr) {
      egl.error = "eglChooseConfig found no RGBA8/depth24 OpenGL configuration";
      return;
    }
  });
  return egl;
}

}  // namespace

Renderer::Renderer(const mjModel* model, const RenderOptions& options)
    : model_(model), options_(options) {
  install_mujoco_handlers();
  if (options_.width <= 0 || options_.height <= 0) {
    throw std::invalid_argument("Renderer: image size must be positive");
  }
  const EglDisplay& egl = egl_display();
  if (!egl.error.empty()) throw std::runtime_error("Renderer: " + egl.error);
  // The API binding is per thread. MuJoCo draws with the fixed-function pipeline: desktop OpenGL,
  // compatibility profile (EGL's default for OpenGL).
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    throw std::runtime_error("Renderer: eglBindAPI(EGL_OPENGL_API) failed");
  }
  EGLContext context = eglCreateContext(egl.display, egl.config, EGL_NO_CONTEXT, nullptr);
  if (context == EGL_NO_CONTEXT) {
    throw std::runtime_error("Renderer: eglCreateContext failed (error " +
                             std::to_string(eglGetError()) + ")");
  }
  egl_context_ = context;
  make_current();

  mjv_defaultScene(&scene_);
  mjr_defaultContext(&context_);
  mjv_defaultOption(&option_);
  mjv_defaultCamera(&camera_);

  // The offscreen buffer's size, MSAA and shadow map come from the model: override them for the
  // creation of the context only (the model is otherwise left as it was).
  auto* visual = const_cast<mjVisual*>(&model_->vis);
  const mjVisual saved = *visual;
  visual->global.offwidth = options_.width;
  visual->global.offheight = options_.height;
  visual->quality.offsamples = options_.msaa_samples;
  if (!options_.shadows) visual->quality.shadowsize = 0;
  const bool made = guarded([this] {
    mjv_makeScene(model_, &scene_, options_.max_geoms);
    mjr_makeContext(model_, &context_, mjFONTSCALE_50);
    mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  });
  *visual = saved;
  if (!made || context_.currentBuffer != mjFB_OFFSCREEN || context_.offWidth < options_.width ||
      context_.offHeight < options_.height) {
    const std::string why = made ? "offscreen buffer unavailable" : last_mujoco_error();
    mjr_freeContext(&context_);
    mjv_freeScene(&scene_);
    eglMakeCurrent(egl.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(egl.display, context);
    throw std::runtime_error("Renderer: MuJoCo context creation failed: " + why);
  }
  scene_.flags[mjRND_SHADOW] = options_.shadows ? 1 : 0;
  scene_.flags[mjRND_REFLECTION] = options_.reflections ? 1 : 0;
  scene_.flags[mjRND_SKYBOX] = options_.skybox ? 1 : 0;
  scene_.flags[mjRND_FOG] = 0;
  bottom_up_.resize(static_cast<size_t>(options_.width) * options_.height * 3);
}

Renderer::~Renderer() {
  const EglDisplay& egl = egl_display();
  make_current();
  mjr_freeContext(&context_);
  mjv_freeScene(&scene_);
  eglMakeCurrent(egl.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(egl.display, static_cast<EGLContext>(egl_context_));
}

void Renderer::make_current() {
  auto context = static_cast<EGLContext>(egl_context_);
  if (eglGetCurrentContext() == context) return;
  // No surface: MuJoCo renders into its own framebuffer object (EGL_KHR_surfaceless_context).
  if (eglMakeCurrent(egl_display().display, EGL_NO_SURFACE, EGL_NO_SURFACE, context) != EGL_TRUE) {
    throw std::runtime_error("Renderer: eglMakeCurrent failed (error " +
                             std::to_string(eglGetError()) + ")");
  }
}

void Renderer::render(mjData* data, int camera_id, std::uint8_t* rgb) {
  make_current();
  if (camera_id >= 0) {
    camera_.type = mjCAMERA_FIXED;
    camera_.fixedcamid = camera_id;
  } else if (camera_.type != mjCAMERA_FREE) {
    mjv_defaultFreeCamera(model_, &camera_);
  }
  const mjrRect viewport = {0, 0, options_.width, options_.height};
  struct Job {
    Renderer* self;
    mjData* data;
    mjrRect viewport;
  } job{this, data, viewport};
  const bool ok = guarded_call(
      [](void* p) {
        auto* j = static_cast<Job*>(p);
        Renderer& r = *j->self;
        mjv_updateScene(r.model_, j->data, &r.option_, nullptr, &r.camera_, mjCAT_ALL, &r.scene_);
        mjr_render(j->viewport, &r.scene_, &r.context_);
        mjr_readPixels(r.bottom_up_.data(), nullptr, j->viewport, &r.context_);
      },
      &job);
  if (!ok) throw std::runtime_error(std::string("Renderer: ") + last_mujoco_error());
  // mjr_readPixels returns OpenGL's bottom-up rows; images are top-down.
  const size_t row = static_cast<size_t>(options_.width) * 3;
  for (int y = 0; y < options_.height; ++y) {
    std::memcpy(rgb + y * row, bottom_up_.data() + (options_.height - 1 - y) * row, row);
  }
}

void Renderer::render(mjData* data, int camera_id, Image* image) {
  image->width = options_.width;
  image->height = options_.height;
  image->rgb.resize(static_cast<size_t>(options_.width) * options_.height * 3);
  render(data, camera_id, image->rgb.data());
}

}  // namespace ntk_sac::tasks
