// What PATCH /sweeps/{id} and PATCH /jobs/{id} take (name, notes, tags) and the tag= and order=
// query parameters of the sweep and job lists. Every refusal is a 400 naming its field.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "http/errors.h"
#include "http/httplib.h"

namespace phri::server {

// The fields given: a name (0 … 100 bytes), notes (≤ 10000 bytes) and tags (≤ 32 of them,
// duplicates dropped, order kept); each optional.
struct Annotation {
  std::optional<std::string> name, notes;
  std::optional<std::vector<std::string>> tags;
};

// The body of a PATCH: unknown fields refused by name; a tag is 1 to 32 letters, digits,
// '.', '_', ':' or '-', starting with a letter or digit (field "tags[i]" otherwise).
Refusal read_annotation(const nlohmann::json& body, Annotation* out);
// A whole PATCH request of the record named what ("sweep", "job") whose id is the path's
// id_text: no query parameters, the id, then the body as read_annotation reads it.
Refusal read_patch(const httplib::Request& req, const std::string& id_text, const char* what,
                   int64_t* id, Annotation* out);

// ?tag=T (a tag as above; nullopt when absent) and ?order=asc|desc (true for desc, the default
// asc) of a list.
Refusal read_list_order(const httplib::Request& req, std::optional<std::string>* tag,
                        bool* descending);

}  // namespace phri::server
