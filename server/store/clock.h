// Wall-clock time as Unix seconds, the unit of every time in the store.
#pragma once

#include <chrono>

namespace phri::server {

inline double unix_now() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

}  // namespace phri::server
