// docs/model.md's config key table ("Config keys and presets") against the engine's
// (config_keys()): the same keys in the same order, the same defaults and the same ranges.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "phri/train_config.h"

namespace phri {
namespace {

struct DocRow {
  std::string key, default_text, range;
};

std::string strip(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c != '`') out += c;
  }
  const size_t first = out.find_first_not_of(' ');
  if (first == std::string::npos) return "";
  return out.substr(first, out.find_last_not_of(' ') - first + 1);
}

// The cells of a table row "| a | b \| c | d |", split at unescaped '|'.
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  for (size_t i = 1; i < line.size(); ++i) {
    if (line[i] == '\\' && i + 1 < line.size() && line[i + 1] == '|') {
      cell += '|';
      ++i;
    } else if (line[i] == '|') {
      out.push_back(strip(cell));
      cell.clear();
    } else {
      cell += line[i];
    }
  }
  return out;
}

// The rows of the first table after the "## Config keys and presets" heading.
std::vector<DocRow> doc_rows() {
  std::ifstream in(PHRI_SOURCE_DIR "/docs/model.md");
  std::string line;
  bool in_section = false;
  bool in_table = false;
  std::vector<DocRow> rows;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) in_section = line == "## Config keys and presets";
    if (!in_section) continue;
    if (line.rfind("| `", 0) == 0) {
      in_table = true;
      const std::vector<std::string> c = cells(line);
      if (c.size() == 4) rows.push_back({c[0], c[2], c[3]});
    } else if (in_table) {
      break;
    }
  }
  return rows;
}

TEST(ConfigKeysDoc, TableMatchesTheEngine) {
  const std::vector<DocRow> rows = doc_rows();
  const std::vector<ConfigKeyInfo> keys = config_keys();
  ASSERT_FALSE(rows.empty()) << "no key table under \"## Config keys and presets\"";
  std::vector<std::string> doc_names, engine_names;
  for (const DocRow& r : rows) doc_names.push_back(r.key);
  for (const ConfigKeyInfo& k : keys) engine_names.push_back(k.name);
  ASSERT_EQ(doc_names, engine_names) << "docs/model.md's keys or their order";
  for (size_t i = 0; i < keys.size(); ++i) {
    const ConfigKeyInfo& key = keys[i];
    const DocRow& row = rows[i];
    EXPECT_EQ(row.range, key.range) << key.name << ": allowed";
    if (key.default_value.is_string()) {
      EXPECT_EQ(row.default_text, key.default_value.get<std::string>()) << key.name;
      continue;
    }
    char* end = nullptr;
    const double doc_value = std::strtod(row.default_text.c_str(), &end);
    ASSERT_TRUE(end != row.default_text.c_str() && *end == '\0')
        << key.name << ": default \"" << row.default_text << "\" is not a number";
    const double value = key.default_value.get<double>();
    EXPECT_LE(std::abs(doc_value - value), 1e-12 * std::abs(value)) << key.name << ": default";
  }
}

TEST(ConfigKeys, BoundsAgreeWithTheChecks) {
  for (const ConfigKeyInfo& key : config_keys()) {
    TrainConfig config;
    const auto set = [&](double v) {
      std::ostringstream text;
      text.precision(17);
      text << v;
      return apply_override(config, key.name + "=" + text.str()).ok();
    };
    if (key.kind == "enum") {
      for (const std::string& v : key.values)
        EXPECT_TRUE(apply_override(config, key.name + "=" + v).ok());
      EXPECT_FALSE(apply_override(config, key.name + "=nothing").ok());
      continue;
    }
    ASSERT_FALSE(key.minimum.is_null()) << key.name;
    const double lo = key.minimum.get<double>();
    EXPECT_EQ(set(lo), !key.exclusive_minimum) << key.name;
    EXPECT_FALSE(set(key.kind == "integer" ? lo - 1 : lo - 1e-3)) << key.name;
    if (!key.maximum.is_null()) {
      const double hi = key.maximum.get<double>();
      EXPECT_EQ(set(hi), !key.exclusive_maximum) << key.name;
      EXPECT_FALSE(set(key.kind == "integer" ? hi + 1 : hi + 1e-3)) << key.name;
    }
    EXPECT_EQ(to_json(config).count(key.name), 1u);
    EXPECT_EQ(to_json(key)["default"], to_json(TrainConfig{})[key.name]) << key.name;
  }
}

}  // namespace
}  // namespace phri
