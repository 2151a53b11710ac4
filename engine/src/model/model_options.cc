#include "phri/model_options.h"

namespace phri {

Result<Flags> parse_flags(const std::string& text) {
  // Accepts the ASCII '-' and the typographic minus U+2212 the paper prints.
  std::string ascii;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 3, "\xE2\x88\x92") == 0) {
      ascii += '-';
      i += 2;
    } else {
      ascii += text[i];
    }
  }
  const char letters[3] = {'D', 'A', 'C'};
  bool on[3] = {false, false, false};
  bool valid = ascii.size() == 6;
  for (int k = 0; valid && k < 3; ++k) {
    const char sign = ascii[2 * k];
    valid = (sign == '+' || sign == '-') && ascii[2 * k + 1] == letters[k];
    on[k] = sign == '+';
  }
  if (!valid) {
    return Status::InvalidArgument("bad flags \"" + text +
                                   "\": expected a sign (+ or -) before each of D, A, C in "
                                   "that order, e.g. +D+A+C")
        .with_field("flags");
  }
  Flags flags;
  flags.dynamics = on[0];
  flags.auxiliary = on[1];
  flags.complex_rc = on[2];
  return flags;
}

std::string to_string(const Flags& flags) {
  std::string out;
  out += flags.dynamics ? "+D" : "-D";
  out += flags.auxiliary ? "+A" : "-A";
  out += flags.complex_rc ? "+C" : "-C";
  return out;
}

std::vector<std::string> all_conditions() {
  std::vector<std::string> out;
  for (int code = 0; code < 8; ++code) {
    Flags flags;
    flags.dynamics = (code & 4) != 0;
    flags.auxiliary = (code & 2) != 0;
    flags.complex_rc = (code & 1) != 0;
    out.push_back(to_string(flags));
  }
  return out;
}

}  // namespace phri
