// Offscreen rendering: frames are not blank, follow the state, are top-down; PNG round trip.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "ntk_sac/tasks/image.h"
#include "ntk_sac/tasks/renderer.h"
#include "ntk_sac/tasks/task.h"

namespace ntk_sac::tasks {
namespace {

double pixel_variance(const Image& image) {
  double sum = 0, sum2 = 0;
  for (std::uint8_t v : image.rgb) {
    sum += v;
    sum2 += double(v) * v;
  }
  const double n = image.rgb.size();
  return sum2 / n - (sum / n) * (sum / n);
}

double mean_abs_difference(const Image& a, const Image& b) {
  double total = 0;
  for (size_t i = 0; i < a.rgb.size(); ++i) total += std::abs(int(a.rgb[i]) - int(b.rgb[i]));
  return total / a.rgb.size();
}

// Pixels of the pendulum's orange ball and pole (red well above blue), in the top / bottom half.
std::pair<int, int> orange_pixels_top_bottom(const Image& image) {
  int top = 0, bottom = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const std::uint8_t* p = &image.rgb[3 * (y * image.width + x)];
      if (p[0] > p[2] + 60) (y < image.height / 2 ? top : bottom)++;
    }
  }
  return {top, bottom};
}

void set_pendulum_angle(Task& task, double angle) {
  task.data()->qpos[0] = angle;
  task.data()->qvel[0] = 0;
  mj_forward(task.model(), task.data());
}

TEST(Render, FramesAreNotBlankAndFollowTheState) {
  auto task = make_task("pendulum_swingup");
  set_pendulum_angle(*task, 0);  // upright
  const Image up = task->render(84, 84);
  ASSERT_EQ(up.width, 84);
  ASSERT_EQ(up.height, 84);
  ASSERT_EQ(up.rgb.size(), 84u * 84 * 3);
  EXPECT_GT(pixel_variance(up), 100.0);
  set_pendulum_angle(*task, M_PI);  // hanging down
  const Image down = task->render(84, 84);
  EXPECT_GT(mean_abs_difference(up, down), 1.0);
  // Rows are top-down: the upright ball is in the upper half of the image, the hanging one below.
  const auto [up_top, up_bottom] = orange_pixels_top_bottom(up);
  const auto [down_top, down_bottom] = orange_pixels_top_bottom(down);
  EXPECT_GT(up_top, 2 * up_bottom + 10) << up_top << " " << up_bottom;
  EXPECT_GT(down_bottom, 2 * down_top + 10) << down_top << " " << down_bottom;
  // Rendering is a pure function of the state.
  set_pendulum_angle(*task, 0);
  EXPECT_EQ(task->render(84, 84).rgb, up.rgb);
}

TEST(Render, EveryTaskRendersANonBlankFrameAndOtherSizes) {
  for (const std::string& name : task_names()) {
    auto task = make_task(name);
    EXPECT_GT(pixel_variance(task->render(84, 84)), 20.0) << name;
  }
  auto task = make_task("cartpole_swingup");
  const Image& wide = task->render(120, 64);
  EXPECT_EQ(wide.width, 120);
  EXPECT_EQ(wide.height, 64);
  EXPECT_GT(pixel_variance(wide), 20.0);
}

TEST(Render, TwoRenderersCoexist) {
  auto a = make_task("cartpole_balance");
  auto b = make_task("finger_spin");
  const Image first = a->render();
  const Image other = b->render();
  EXPECT_EQ(a->render().rgb, first.rgb);  // a's context is made current again
  EXPECT_GT(mean_abs_difference(first, other), 1.0);
}

TEST(Render, RendererOptionsAndFreeCamera) {
  auto task = make_task("acrobot_swingup");
  RenderOptions options;
  options.width = 32;
  options.height = 48;
  Renderer renderer(task->model(), options);
  Image image;
  renderer.render(task->data(), -1, &image);
  EXPECT_EQ(image.width, 32);
  EXPECT_EQ(image.height, 48);
  EXPECT_GT(pixel_variance(image), 20.0);
}

TEST(Image, PngRoundTrip) {
  Image image;
  image.width = 5;
  image.height = 3;
  for (int i = 0; i < 5 * 3 * 3; ++i) image.rgb.push_back(static_cast<std::uint8_t>(i * 17));
  const std::string path =
      std::filesystem::temp_directory_path() / ("ntk_sac_png_" + std::to_string(getpid()) + ".png");
  write_png(path, image);
  const Image back = read_png(path);
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 3);
  EXPECT_EQ(back.rgb, image.rgb);
  std::filesystem::remove(path);
  EXPECT_THROW(write_png("/nonexistent/dir/x.png", image), std::runtime_error);
  EXPECT_THROW(read_png("/nonexistent.png"), std::runtime_error);
}

}  // namespace
}  // namespace ntk_sac::tasks
