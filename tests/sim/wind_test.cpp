#include "aeroasis/sim/wind.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "aeroasis/core/pose.hpp"

namespace aeroasis {
namespace {

WindSpec Gusty() {
  WindSpec w;
  w.mean_speed_mps = 5.0;
  w.from_direction_deg = 270.0;
  w.gust_stddev_mps = 1.0;
  w.gust_timescale_s = 20.0;
  w.spatial_variation_mps = 0.8;
  w.spatial_scale_m = 2000.0;
  w.shift_interval_s = 300.0;
  w.shift_stddev_deg = 15.0;
  return w;
}

TEST(WindField, WesterlyBlowsTowardTheEast) {
  WindSpec w;
  w.mean_speed_mps = 5.0;
  w.from_direction_deg = 270.0;
  const WindField field(w, 1, 0.0);
  const Eigen::Vector3d v = field.Wind({0, 0, 100}, 50.0);
  EXPECT_NEAR(v.x(), 5.0, 1e-9);
  EXPECT_NEAR(v.y(), 0.0, 1e-9);
}

TEST(WindField, DependsOnlyOnSeedPositionAndTimeNotQueryOrder) {
  const WindField a(Gusty(), 9, 0.0), b(Gusty(), 9, 0.0), c(Gusty(), 10, 0.0);
  const Eigen::Vector3d late_first = b.Wind({100, 200, 50}, 3000.0);
  for (double t = 0; t < 3000.0; t += 7.3) a.Wind({0, 0, 0}, t);
  EXPECT_EQ(a.Wind({100, 200, 50}, 3000.0), late_first);
  EXPECT_NE(c.Wind({100, 200, 50}, 3000.0), late_first);
}

TEST(WindField, GustsHaveTheSpecifiedSpreadAndVaryInSpaceAndTime) {
  WindSpec w = Gusty();
  w.spatial_variation_mps = 0.0;
  w.shift_interval_s = 0.0;
  const WindField field(w, 4, 0.0);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (double t = 0; t < 40000.0; t += 10.0, ++n) {
    const double gx = field.Wind({0, 0, 0}, t).x() - 5.0;
    sum += gx;
    sum2 += gx * gx;
  }
  const double sd = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  EXPECT_NEAR(sd, 1.0, 0.15);
  const WindField spatial(Gusty(), 4, 0.0);
  EXPECT_GT((spatial.Wind({0, 0, 0}, 0) - spatial.Wind({1000, 0, 0}, 0)).norm(), 0.05);
}

TEST(WindField, DirectionShiftsAreBoundedAndHappen) {
  WindSpec w = Gusty();
  w.gust_stddev_mps = 0;
  w.spatial_variation_mps = 0;
  const WindField field(w, 12, 0.0);
  double max_dev = 0;
  for (double t = 0; t < 20000; t += 30) {
    const Eigen::Vector3d v = field.Wind({0, 0, 0}, t);
    const double from = WrapDeg360(HeadingDegOf(v.head<2>()) + 180.0);
    max_dev = std::max(max_dev, std::abs(WrapDeg180(from - 270.0)));
  }
  EXPECT_GT(max_dev, 5.0);
  EXPECT_LT(max_dev, 90.0);
}

TEST(WindField, ShearStrengthensWindWithHeight) {
  WindSpec w;
  w.mean_speed_mps = 4.0;
  w.shear_per_km = 0.5;
  const WindField field(w, 1, 100.0);
  EXPECT_NEAR(field.Wind({0, 0, 1100}, 0).norm(), 6.0, 1e-9);
}

}  // namespace
}  // namespace aeroasis
