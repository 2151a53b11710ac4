// Reading what a request sends: a JSON body taken field by field (so that unknown fields are
// refused by name), typed and range-checked values, query parameters, paging and path ids.
// Every refusal is a 400 (404 for an id that names nothing) with the field it is about.
// Stateless apart from one JsonFields per object; safe from several threads.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "http/errors.h"
#include "http/httplib.h"
#include "store/store.h"

namespace phri::server {

// Parses a body that must be one JSON object: invalid_json when it does not parse (the message
// says where), wrong_type (field "body") when it is not an object.
Refusal parse_json_object(const std::string& body, nlohmann::json* out);

// Checks one JSON value: an integer (or a float with no fraction) in [lo, hi].
Refusal json_integer(const nlohmann::json& value, const std::string& field, int64_t lo, int64_t hi,
                     int64_t* out);
// A string of min_len … max_len bytes without control characters.
Refusal json_string(const nlohmann::json& value, const std::string& field, size_t min_len,
                    size_t max_len, std::string* out);

// The fields of one JSON object, taken by name. Names in errors carry the prefix
// ("simulator.seed"). The object must outlive this.
class JsonFields {
 public:
  explicit JsonFields(const nlohmann::json& object, std::string prefix = "");

  // The field's value, or nullptr when it is absent or null (null means "the default");
  // marks it as known.
  const nlohmann::json* take(const std::string& name);
  // Leaves *out as it is when the field is absent; missing_field when required and absent.
  Refusal string(const std::string& name, size_t min_len, size_t max_len, std::string* out,
                 bool required = false);
  Refusal integer(const std::string& name, int64_t lo, int64_t hi, int64_t* out,
                  bool required = false);
  // unknown_field for the first field that was not taken.
  Refusal finish() const;
  std::string path(const std::string& name) const { return prefix_ + name; }

 private:
  const nlohmann::json& object_;
  std::string prefix_;
  std::set<std::string> taken_;
};

// unknown_field for a query parameter not in allowed.
Refusal check_query(const httplib::Request& req, std::initializer_list<const char*> allowed);
// Which of a job's checkpoints test metrics come from: the last epoch's (the paper's protocol)
// or the epoch with the lowest validation objective (docs/metrics.md#validation-objective).
enum class CheckpointChoice { kLast, kBest };
// The "checkpoint" query parameter: "last" (also when absent) or "best"; 400 naming it otherwise.
Refusal checkpoint_choice(const httplib::Request& req, CheckpointChoice* out);
// A query parameter as an integer in [lo, hi]; def when absent.
Refusal query_integer(const httplib::Request& req, const char* name, int64_t def, int64_t lo,
                      int64_t hi, int64_t* out);
// limit (1 … 500, default 50) and offset (≥ 0, default 0).
Refusal query_page(const httplib::Request& req, Page* out);
// A resource id from the path: a positive decimal integer, else 404 naming "id".
Refusal path_id(const std::string& text, const std::string& what, int64_t* out);

// A creating POST's Idempotency-Key header (1 … 200 bytes) and a hash of what it asks for
// (request: its JSON body's dump(), or what identifies an upload), both left empty without
// such a header.
Refusal read_idempotency_key(const httplib::Request& req, const std::string& request,
                             IdempotencyKey* out);

}  // namespace phri::server
