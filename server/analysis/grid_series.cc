#include "analysis/grid_series.h"

namespace phri::server {

using nlohmann::json;

std::vector<json> grid_points(const json& grid) {
  std::vector<json> points = {json::object()};
  if (!grid.is_object()) return points;
  for (auto it = grid.begin(); it != grid.end(); ++it) {
    if (!it.value().is_array() || it.value().empty()) continue;
    std::vector<json> next;
    for (const json& point : points) {
      for (const json& value : it.value()) {
        json p = point;
        p[it.key()] = value;
        next.push_back(std::move(p));
      }
    }
    points = std::move(next);
  }
  return points;
}

std::vector<Series> sweep_series(const SweepRecord& sweep) {
  const std::vector<json> points = grid_points(sweep.grid);
  std::vector<Series> out;
  for (const std::string& condition : sweep.conditions) {
    for (const json& point : points) out.push_back({condition, point});
  }
  return out;
}

bool in_series(const Series& series, const std::string& condition, const json& grid) {
  return series.condition == condition && series.grid == grid;
}

}  // namespace phri::server
