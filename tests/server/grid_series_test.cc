// A sweep's rows: the points of a grid (every combination, keys alphabetical, the last varying
// fastest), conditions outer, and which jobs belong to a row.
#include "analysis/grid_series.h"

#include <gtest/gtest.h>

namespace phri::server {
namespace {

using nlohmann::json;

TEST(GridSeries, PointsAreEveryCombinationWithTheLastKeyFastest) {
  const std::vector<json> points = grid_points({{"n_rc", {20, 40}}, {"lr", {0.001, 0.01, 0.1}}});
  ASSERT_EQ(points.size(), 6u);
  EXPECT_EQ(points[0], (json{{"lr", 0.001}, {"n_rc", 20}}));
  EXPECT_EQ(points[1], (json{{"lr", 0.001}, {"n_rc", 40}}));
  EXPECT_EQ(points[2], (json{{"lr", 0.01}, {"n_rc", 20}}));
  EXPECT_EQ(points[5], (json{{"lr", 0.1}, {"n_rc", 40}}));
  EXPECT_EQ(grid_points(json::object()), std::vector<json>{json::object()});
  EXPECT_EQ(grid_points(nullptr), std::vector<json>{json::object()});
}

TEST(GridSeries, RowsAreConditionsOuterAndMatchTheirJobs) {
  SweepRecord sweep;
  sweep.conditions = {"+D+A+C", "-D-A-C"};
  sweep.grid = {{"n_rc", {20, 40}}};
  const std::vector<Series> rows = sweep_series(sweep);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[1].condition, "+D+A+C");
  EXPECT_EQ(rows[1].grid, (json{{"n_rc", 40}}));
  EXPECT_EQ(rows[2].condition, "-D-A-C");
  EXPECT_EQ(rows[2].grid, (json{{"n_rc", 20}}));
  EXPECT_TRUE(in_series(rows[1], "+D+A+C", {{"n_rc", 40}}));
  EXPECT_TRUE(in_series(rows[1], "+D+A+C", {{"n_rc", 40.0}}));  // the same value as a double
  EXPECT_FALSE(in_series(rows[1], "+D+A+C", {{"n_rc", 20}}));
  EXPECT_FALSE(in_series(rows[1], "-D-A-C", {{"n_rc", 40}}));
  // Without a grid a row is a condition, and its jobs have the empty point.
  sweep.grid = json::object();
  const std::vector<Series> plain = sweep_series(sweep);
  ASSERT_EQ(plain.size(), 2u);
  EXPECT_TRUE(in_series(plain[0], "+D+A+C", json::object()));
}

}  // namespace
}  // namespace phri::server
