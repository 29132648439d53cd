// Offscreen rendering: a non-trivial 64x64 frame that changes when the body moves, the point
// mass's lagging follow camera, bad cameras.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>

#include "envs/env.h"
#include "render/renderer.h"

namespace dodont::render {
namespace {

// Distinct colours and the mean absolute difference between two frames.
size_t distinct_colours(const std::vector<uint8_t>& f) {
  std::set<uint32_t> c;
  for (size_t i = 0; i + 2 < f.size(); i += 3) c.insert(f[i] << 16 | f[i + 1] << 8 | f[i + 2]);
  return c.size();
}
double mean_abs_diff(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += std::abs(int(a[i]) - int(b[i]));
  return s / static_cast<double>(a.size());
}

class RenderTest : public ::testing::TestWithParam<const char*> {};

TEST_P(RenderTest, FrameIsNonTrivialAndFollowsTheBody) {
  const std::string name = GetParam();
  auto model = envs::load_robot(*envs::robot_from_name(name));
  envs::Env env(model);
  RenderConfig rc;
  rc.camera = default_camera(name);
  Renderer r(env.mj_model(), rc);
  ASSERT_EQ(r.frame_bytes(), 64u * 64u * 3u);
  env.reset(3);
  std::vector<uint8_t> a(r.frame_bytes()), a2(r.frame_bytes()), b(r.frame_bytes());
  r.render(env.mj_data(), a);
  r.render(env.mj_data(), a2);
  EXPECT_EQ(a, a2) << "the same state must give the same frame";
  EXPECT_GT(distinct_colours(a), 8u) << "a blank or flat frame";
  // Move the body: the point mass 0.3 m along x (the follow camera sees the floor shift), the
  // others by their joints' effect through a few random steps.
  mjData* d = env.mj_data();
  d->qpos[0] += 0.3;
  if (name != "point_mass") d->qpos[2] += 0.5;  // cheetah rooty / quadruped root z
  env.refresh_observation();
  r.render(d, b);
  EXPECT_GT(mean_abs_diff(a, b), 0.5) << name << ": moving the body did not change the frame";
}

INSTANTIATE_TEST_SUITE_P(Robots, RenderTest,
                         ::testing::Values("point_mass", "cheetah", "quadruped"));

TEST(Render, PointMassMovingRightShiftsTheFloorLeft) {
  auto model = envs::load_robot(envs::Robot::kPointMass);
  envs::Env env(model);
  RenderConfig rc;
  rc.camera = default_camera("point_mass");
  Renderer r(env.mj_model(), rc);
  env.reset(1);
  mjData* d = env.mj_data();
  d->qpos[0] = 0.13;
  d->qpos[1] = 0.07;
  env.refresh_observation();
  std::vector<uint8_t> a(r.frame_bytes()), b(r.frame_bytes());
  r.render(d, a);
  d->qpos[0] += 0.1;  // 0.1 m at 2 m view width: about 3 pixels
  env.refresh_observation();
  r.render(d, b);
  // The best horizontal alignment of b onto a: floor content moves left (negative shift).
  int best = 0;
  double best_err = 1e30;
  for (int s = -6; s <= 6; ++s) {
    double err = 0;
    for (int y = 0; y < 64; ++y) {
      for (int x = 8; x < 56; ++x) {
        for (int ch = 0; ch < 3; ++ch) {
          err += std::abs(int(a[(y * 64 + x) * 3 + ch]) - int(b[(y * 64 + x + s) * 3 + ch]));
        }
      }
    }
    if (err < best_err) best_err = err, best = s;
  }
  EXPECT_LT(best, 0) << "the floor should move left when the ball moves right";
}

// The ball's mean image column (its orange pixels: red well above blue; the floor is blue).
double ball_column(const std::vector<uint8_t>& f) {
  double sum = 0, n = 0;
  for (int i = 0; i < 64 * 64; ++i) {
    if (f[3 * i] > f[3 * i + 2] + 40) sum += i % 64, n += 1;
  }
  return n > 0 ? sum / n : -1;
}

// The lagging camera is what lets a 64 x 64 frame show which way the ball moves.
TEST(Render, PointMassCameraLagPutsTheBallAheadOfCentre) {
  auto model = envs::load_robot(envs::Robot::kPointMass);
  envs::Env env(model);
  RenderConfig rc;
  rc.camera = default_camera("point_mass");
  ASSERT_GT(rc.camera.lag, 0);
  Renderer r(env.mj_model(), rc);
  env.reset(1);
  mjData* d = env.mj_data();
  std::vector<uint8_t> f(r.frame_bytes());
  for (const double vx : {0.0, 2.0, -2.0}) {
    d->qvel[0] = vx;
    d->qvel[1] = 0;
    mj_forward(env.mj_model(), d);
    r.render(d, f);
    const double col = ball_column(f);
    ASSERT_GE(col, 0) << "no ball in the frame at vx " << vx;
    // 0.25 s x 2 m/s = 0.5 m ahead; the 2 m high camera sees about 1.66 m over 64 pixels.
    if (vx == 0) {
      EXPECT_NEAR(col, 31.5, 1.5);
    } else if (vx > 0) {
      EXPECT_GT(col, 31.5 + 12);
    } else {
      EXPECT_LT(col, 31.5 - 12);
    }
  }
}

TEST(Render, BadCameraAndSizeAreErrors) {
  auto model = envs::load_robot(envs::Robot::kPointMass);
  RenderConfig rc;
  rc.camera = {"no_such_camera", 0};
  EXPECT_THROW(Renderer(model->mj(), rc), RenderError);
  rc.camera = {"follow:no_such_body", 1};
  EXPECT_THROW(Renderer(model->mj(), rc), RenderError);
  rc.camera = default_camera("point_mass");
  rc.width = 100000;
  EXPECT_THROW(Renderer(model->mj(), rc), RenderError);
  EXPECT_THROW(default_camera("walker"), RenderError);
}

// Floor::kGradient (the paper's coloured floor): the frame tells where the robot is. With the
// MJCF's own checker floor, the cheetah at x = -5 m and at x = +5 m (whole 1 m squares apart)
// renders the same frame; with the gradient floor the floor rows are redder at +5 and bluer at -5.
TEST(Render, GradientFloorShowsWhereTheCheetahIs) {
  auto model = envs::load_robot(envs::Robot::kCheetah);
  envs::Env env(model);
  auto frame_at = [&](Floor floor, double x) {
    RenderConfig rc;
    rc.camera = default_camera("cheetah");
    rc.floor = floor;
    Renderer r(env.mj_model(), rc);
    env.reset(3);
    env.mj_data()->qpos[0] = x;
    env.refresh_observation();
    std::vector<uint8_t> f(r.frame_bytes());
    r.render(env.mj_data(), f);
    return f;
  };
  // Mean red minus mean blue over the bottom 12 rows (floor only, below the body).
  auto red_minus_blue = [](const std::vector<uint8_t>& f) {
    double s = 0;
    const size_t row = 64 * 3;
    for (size_t i = (64 - 12) * row; i < f.size(); i += 3) s += int(f[i]) - int(f[i + 2]);
    return s / (12.0 * 64.0);
  };
  const auto plain_left = frame_at(Floor::kModel, -5.0), plain_right = frame_at(Floor::kModel, 5.0);
  EXPECT_LT(mean_abs_diff(plain_left, plain_right), 0.5) << "the checker floor looks the same";
  const auto left = frame_at(Floor::kGradient, -5.0), right = frame_at(Floor::kGradient, 5.0);
  EXPECT_GT(red_minus_blue(right), red_minus_blue(left) + 40.0)
      << "x = +5: " << red_minus_blue(right) << ", x = -5: " << red_minus_blue(left);
  EXPECT_GT(mean_abs_diff(left, right), 10.0);
  // The caller's model is not touched: its own floor renders as before.
  EXPECT_EQ(frame_at(Floor::kModel, -5.0), plain_left);
}

TEST(Render, FloorNamesAndAModelWithoutAFloorPlane) {
  Floor f = Floor::kModel;
  EXPECT_TRUE(floor_from_name("gradient", &f));
  EXPECT_EQ(f, Floor::kGradient);
  EXPECT_STREQ(floor_name(f), "gradient");
  EXPECT_FALSE(floor_from_name("wood", &f));
  // A model whose floor plane has no texture: the gradient floor has nothing to recolour.
  const std::string path = ::testing::TempDir() + "/untextured_floor.xml";
  std::ofstream(path) << "<mujoco><worldbody><geom type='plane' size='5 5 1'/>"
                         "<body><freejoint/><geom type='sphere' size='0.1'/></body>"
                         "</worldbody></mujoco>";
  char error[300] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof error);
  ASSERT_NE(m, nullptr) << error;
  RenderConfig rc;
  rc.camera = {"follow:world", 2.0, 0.0};
  rc.floor = Floor::kGradient;
  try {
    Renderer r(m, rc);
    ADD_FAILURE() << "no error for a floor without a texture";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("no floor plane with a 2d texture"), std::string::npos)
        << e.what();
  }
  mj_deleteModel(m);
}

}  // namespace
}  // namespace dodont::render
