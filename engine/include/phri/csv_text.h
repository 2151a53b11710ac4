// One field of a CSV row as RFC 4180 writes it: as it is unless it holds a comma, a quote or a
// line break; then in double quotes, its quotes doubled.
#pragma once

#include <string>

namespace phri {

std::string csv_field(const std::string& text);

}  // namespace phri
