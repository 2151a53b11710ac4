#include "api/request_fields.h"

#include <charconv>
#include <cmath>

namespace phri::server {
namespace {

using nlohmann::json;

const char* type_name(const json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

// Whole-string decimal integer.
bool parse_int(const std::string& text, int64_t* out) {
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, *out);
  return ec == std::errc() && ptr == end;
}

}  // namespace

Refusal parse_json_object(const std::string& body, json* out) {
  try {
    *out = json::parse(body);
  } catch (const json::parse_error& e) {
    // e.what() reads "[json.exception.parse_error.101] parse error at line 1, column 2: ...".
    std::string what = e.what();
    const size_t at = what.find("] ");
    if (at != std::string::npos) what = what.substr(at + 2);
    return ApiError::bad_request("invalid_json", "the body is not valid JSON: " + what, "body");
  } catch (const json::out_of_range&) {  // a number beyond double, such as 1e999
    return ApiError::bad_request("invalid_json",
                                 "the body is not valid JSON: a number is out of range", "body");
  }
  if (!out->is_object()) {
    return ApiError::bad_request(
        "wrong_type", std::string("the body must be a JSON object, not ") + type_name(*out),
        "body");
  }
  return std::nullopt;
}

Refusal json_integer(const json& value, const std::string& field, int64_t lo, int64_t hi,
                     int64_t* out) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (value.is_number_unsigned()) {
    const uint64_t v = value.get<uint64_t>();
    if (v > static_cast<uint64_t>(hi) || (lo >= 0 && v < static_cast<uint64_t>(lo))) {
      return ApiError::bad_request("out_of_range", field + " must be an integer in " + range,
                                   field);
    }
    *out = static_cast<int64_t>(v);
    return std::nullopt;
  }
  double d = 0;
  if (value.is_number_integer()) {
    d = static_cast<double>(value.get<int64_t>());
  } else if (value.is_number_float() && std::isfinite(value.get<double>()) &&
             std::floor(value.get<double>()) == value.get<double>()) {
    d = value.get<double>();
  } else {
    return ApiError::bad_request("wrong_type",
                                 field + " must be an integer, not " + type_name(value), field);
  }
  if (d < static_cast<double>(lo) || d > static_cast<double>(hi)) {
    return ApiError::bad_request("out_of_range", field + " must be an integer in " + range, field);
  }
  *out = value.is_number_integer() ? value.get<int64_t>() : static_cast<int64_t>(d);
  if (*out < lo || *out > hi) {
    return ApiError::bad_request("out_of_range", field + " must be an integer in " + range, field);
  }
  return std::nullopt;
}

Refusal json_string(const json& value, const std::string& field, size_t min_len, size_t max_len,
                    std::string* out) {
  if (!value.is_string()) {
    return ApiError::bad_request("wrong_type", field + " must be a string, not " + type_name(value),
                                 field);
  }
  const std::string& s = value.get_ref<const std::string&>();
  if (s.size() < min_len || s.size() > max_len) {
    return ApiError::bad_request("out_of_range",
                                 field + " must have " + std::to_string(min_len) + " to " +
                                     std::to_string(max_len) + " bytes",
                                 field);
  }
  for (char c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      return ApiError::bad_request("invalid_argument",
                                   field + " must not contain control characters", field);
    }
  }
  *out = s;
  return std::nullopt;
}

JsonFields::JsonFields(const json& object, std::string prefix)
    : object_(object), prefix_(std::move(prefix)) {}

const json* JsonFields::take(const std::string& name) {
  taken_.insert(name);
  auto it = object_.find(name);
  return it == object_.end() || it->is_null() ? nullptr : &*it;
}

Refusal JsonFields::string(const std::string& name, size_t min_len, size_t max_len,
                           std::string* out, bool required) {
  const json* v = take(name);
  if (v == nullptr) {
    if (!required) return std::nullopt;
    return ApiError::bad_request("missing_field", path(name) + " is required", path(name));
  }
  return json_string(*v, path(name), min_len, max_len, out);
}

Refusal JsonFields::integer(const std::string& name, int64_t lo, int64_t hi, int64_t* out,
                            bool required) {
  const json* v = take(name);
  if (v == nullptr) {
    if (!required) return std::nullopt;
    return ApiError::bad_request("missing_field", path(name) + " is required", path(name));
  }
  return json_integer(*v, path(name), lo, hi, out);
}

Refusal JsonFields::finish() const {
  for (auto it = object_.begin(); it != object_.end(); ++it) {
    if (!taken_.count(it.key())) {
      std::string known;
      for (const std::string& k : taken_) known += (known.empty() ? "" : ", ") + k;
      return ApiError::bad_request(
          "unknown_field", "unknown field \"" + path(it.key()) + "\" (known: " + known + ")",
          path(it.key()));
    }
  }
  return std::nullopt;
}

Refusal check_query(const httplib::Request& req, std::initializer_list<const char*> allowed) {
  // Names from the URL only: httplib also files a form-encoded body (curl -d without a JSON
  // Content-Type) under params.
  const size_t q = req.target.find('?');
  if (q == std::string::npos) return std::nullopt;
  httplib::Params query;
  httplib::detail::parse_query_text(req.target.substr(q + 1), query);
  for (const auto& [name, value] : query) {
    bool known = false;
    for (const char* a : allowed) known = known || name == a;
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      return ApiError::bad_request(
          "unknown_field",
          "unknown query parameter \"" + name + "\"" +
              (list.empty() ? std::string(" (this route takes none)") : " (known: " + list + ")"),
          name);
    }
  }
  return std::nullopt;
}

Refusal checkpoint_choice(const httplib::Request& req, CheckpointChoice* out) {
  const std::string text = req.has_param("checkpoint") ? req.get_param_value("checkpoint") : "last";
  if (text != "last" && text != "best") {
    return ApiError::bad_request(
        "invalid_argument", "checkpoint must be last or best, not \"" + text + "\"", "checkpoint");
  }
  *out = text == "best" ? CheckpointChoice::kBest : CheckpointChoice::kLast;
  return std::nullopt;
}

Refusal query_integer(const httplib::Request& req, const char* name, int64_t def, int64_t lo,
                      int64_t hi, int64_t* out) {
  if (!req.has_param(name)) {
    *out = def;
    return std::nullopt;
  }
  const std::string text = req.get_param_value(name);
  int64_t v = 0;
  if (!parse_int(text, &v)) {
    return ApiError::bad_request("wrong_type", std::string(name) + " must be an integer", name);
  }
  if (v < lo || v > hi) {
    return ApiError::bad_request("out_of_range",
                                 std::string(name) + " must be an integer in [" +
                                     std::to_string(lo) + ", " + std::to_string(hi) + "]",
                                 name);
  }
  *out = v;
  return std::nullopt;
}

Refusal query_page(const httplib::Request& req, Page* out) {
  if (Refusal r = query_integer(req, "limit", 50, 1, 500, &out->limit)) return r;
  return query_integer(req, "offset", 0, 0, INT64_MAX / 2, &out->offset);
}

Refusal path_id(const std::string& text, const std::string& what, int64_t* out) {
  if (!parse_int(text, out) || *out < 1 || text[0] == '+') {
    return ApiError::not_found(
        what + " \"" + text + "\" does not exist (ids are positive integers)", "id");
  }
  return std::nullopt;
}

namespace {

uint64_t fnv1a(const std::string& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

Refusal read_idempotency_key(const httplib::Request& req, const std::string& request,
                             IdempotencyKey* out) {
  constexpr size_t kMaxIdempotencyKey = 200;
  if (!req.has_header("Idempotency-Key")) return std::nullopt;
  if (Refusal r = json_string(req.get_header_value("Idempotency-Key"), "Idempotency-Key", 1,
                              kMaxIdempotencyKey, &out->key)) {
    return r;
  }
  out->request_hash = std::to_string(fnv1a(request));
  return std::nullopt;
}

}  // namespace phri::server
