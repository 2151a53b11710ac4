#include "api/annotation.h"

#include <algorithm>
#include <cctype>

#include "api/request_fields.h"

namespace phri::server {
namespace {

using nlohmann::json;

constexpr size_t kMaxName = 100;
constexpr size_t kMaxNotes = 10000;
constexpr size_t kMaxTags = 32;

bool valid_tag(const std::string& t) {
  if (t.empty() || t.size() > 32 || !std::isalnum(static_cast<unsigned char>(t[0]))) return false;
  for (unsigned char c : t) {
    if (!std::isalnum(c) && c != '.' && c != '_' && c != ':' && c != '-') return false;
  }
  return true;
}

Refusal tag_error(const std::string& field, const std::string& tag) {
  return ApiError::bad_request("invalid_argument",
                               "a tag is 1 to 32 letters, digits, '.', '_', ':' or '-', starting "
                               "with a letter or digit; \"" +
                                   tag.substr(0, 40) + "\" is not one",
                               field);
}

Refusal read_tags(const json& tags, std::vector<std::string>* out) {
  if (!tags.is_array()) {
    return ApiError::bad_request("wrong_type", "tags must be a list of strings", "tags");
  }
  if (tags.size() > kMaxTags)
    return ApiError::bad_request("out_of_range", "at most 32 tags", "tags");
  for (size_t i = 0; i < tags.size(); ++i) {
    const std::string field = "tags[" + std::to_string(i) + "]";
    if (!tags[i].is_string()) {
      return ApiError::bad_request("wrong_type", field + " must be a string", field);
    }
    const std::string t = tags[i].get<std::string>();
    if (!valid_tag(t)) return tag_error(field, t);
    if (std::find(out->begin(), out->end(), t) == out->end()) out->push_back(t);
  }
  return std::nullopt;
}

}  // namespace

Refusal read_annotation(const json& body, Annotation* out) {
  JsonFields f(body);
  std::string name;
  if (body.contains("name") && !body["name"].is_null()) {
    if (Refusal r = f.string("name", 0, kMaxName, &name)) return r;
    out->name = name;
  } else {
    f.take("name");
  }
  if (const json* notes = f.take("notes")) {
    if (!notes->is_string()) {
      return ApiError::bad_request("wrong_type", "notes must be a string", "notes");
    }
    if (notes->get<std::string>().size() > kMaxNotes) {
      return ApiError::bad_request("out_of_range", "notes may hold at most 10000 bytes", "notes");
    }
    out->notes = notes->get<std::string>();
  }
  if (const json* tags = f.take("tags")) {
    std::vector<std::string> list;
    if (Refusal r = read_tags(*tags, &list)) return r;
    out->tags = list;
  }
  return f.finish();
}

Refusal read_list_order(const httplib::Request& req, std::optional<std::string>* tag,
                        bool* descending) {
  if (req.has_param("tag")) {
    *tag = req.get_param_value("tag");
    if (!valid_tag(**tag)) return tag_error("tag", **tag);
  }
  const std::string order = req.has_param("order") ? req.get_param_value("order") : "asc";
  if (order != "asc" && order != "desc") {
    return ApiError::bad_request("invalid_argument", "order must be asc or desc", "order");
  }
  *descending = order == "desc";
  return std::nullopt;
}

Refusal read_patch(const httplib::Request& req, const std::string& id_text, const char* what,
                   int64_t* id, Annotation* out) {
  if (Refusal r = check_query(req, {})) return r;
  if (Refusal r = path_id(id_text, what, id)) return r;
  json body;
  if (Refusal r = parse_json_object(req.body, &body)) return r;
  return read_annotation(body, out);
}

}  // namespace phri::server
