// The rows of a sweep's results: one per condition and grid point. A grid ({"n_rc": [20, 40],
// "lr": [0.001]}) gives its points as the Cartesian product of its value lists; a sweep without
// a grid has the one empty point {}, so its rows are its conditions. Pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "store/records.h"

namespace phri::server {

// One row of a sweep's results: a condition at a grid point ({} without a grid).
struct Series {
  std::string condition;
  nlohmann::json grid = nlohmann::json::object();
};

// The points of a grid: one value per key, keys in alphabetical order with the last varying
// fastest; [{}] for an empty grid (or one that is not an object).
std::vector<nlohmann::json> grid_points(const nlohmann::json& grid);

// The sweep's rows: its conditions in order, each at every point of its grid in order.
std::vector<Series> sweep_series(const SweepRecord& sweep);

// Whether a job of this condition and grid point belongs to the row.
bool in_series(const Series& series, const std::string& condition, const nlohmann::json& grid);

}  // namespace phri::server
