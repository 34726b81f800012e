#include "core/common/json_reader.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace forklane::json {
namespace {

// nlohmann reports the byte offset (1-based) at which parsing failed.
void LineAndColumn(absl::string_view text, size_t byte, size_t* line, size_t* column) {
  *line = 1;
  *column = 1;
  const size_t end = std::min(byte > 0 ? byte - 1 : 0, text.size());
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++*line;
      *column = 1;
    } else {
      ++*column;
    }
  }
}

}  // namespace

absl::string_view TypeName(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::object: return "object";
    case nlohmann::json::value_t::array: return "array";
    case nlohmann::json::value_t::string: return "string";
    case nlohmann::json::value_t::boolean: return "boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float: return "number";
    default: return "unknown";
  }
}

absl::StatusOr<nlohmann::json> Parse(absl::string_view text, absl::string_view source_name) {
  try {
    return nlohmann::json::parse(text.data(), text.data() + text.size());
  } catch (const nlohmann::json::parse_error& e) {
    size_t line = 0;
    size_t column = 0;
    LineAndColumn(text, e.byte, &line, &column);
    // e.what() reads "[json.exception.parse_error.101] parse error at line 1,
    // column 5: syntax error while parsing value - ..."; keep what follows ": ".
    absl::string_view what = e.what();
    const size_t colon = what.find(": ");
    if (colon != absl::string_view::npos) what.remove_prefix(colon + 2);
    return absl::InvalidArgumentError(
        absl::StrCat(source_name, ":", line, ":", column, ": malformed JSON: ", what));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(source_name, ": malformed JSON: ", e.what()));
  }
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open file"));
  std::ostringstream contents;
  contents << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat(path, ": read error"));
  return contents.str();
}

absl::StatusOr<ObjectReader> ObjectReader::Make(const nlohmann::json& value, std::string source,
                                                std::string path) {
  if (!value.is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": ", path.empty() ? "top level" : path,
                                                   ": expected an object, got ", TypeName(value)));
  }
  return ObjectReader(value, std::move(source), std::move(path));
}

std::string ObjectReader::KeyPath(absl::string_view key) const {
  return path_.empty() ? std::string(key) : absl::StrCat(path_, ".", key);
}

absl::Status ObjectReader::Error(absl::string_view key, absl::string_view message) const {
  return absl::InvalidArgumentError(absl::StrCat(source_, ": ", KeyPath(key), ": ", message));
}

absl::Status ObjectReader::Error(absl::string_view message) const {
  return absl::InvalidArgumentError(
      absl::StrCat(source_, ": ", path_.empty() ? "top level" : path_, ": ", message));
}

absl::Status ObjectReader::CheckKeys(std::initializer_list<absl::string_view> allowed) const {
  for (const auto& [key, unused] : value_->items()) {
    bool known = false;
    for (absl::string_view a : allowed) known = known || a == absl::string_view(key);
    if (!known) {
      return Error(key, absl::StrCat("unknown field (expected one of: ",
                                     absl::StrJoin(allowed, ", "), ")"));
    }
  }
  return absl::OkStatus();
}

bool ObjectReader::Has(absl::string_view key) const {
  const auto it = value_->find(std::string(key));
  return it != value_->end() && !it->is_null();
}

absl::StatusOr<std::string> ObjectReader::String(absl::string_view key) const {
  absl::StatusOr<std::optional<std::string>> value = OptionalString(key);
  if (!value.ok()) return value.status();
  if (!value->has_value()) return Error(key, "missing (a string is required)");
  if ((*value)->empty()) return Error(key, "must not be empty");
  return **value;
}

absl::StatusOr<std::optional<std::string>> ObjectReader::OptionalString(
    absl::string_view key) const {
  if (!Has(key)) return std::optional<std::string>();
  const nlohmann::json& v = value_->at(std::string(key));
  if (!v.is_string()) return Error(key, absl::StrCat("expected a string, got ", TypeName(v)));
  return std::optional<std::string>(v.get<std::string>());
}

absl::StatusOr<double> ObjectReader::Number(absl::string_view key) const {
  absl::StatusOr<std::optional<double>> value = OptionalNumber(key);
  if (!value.ok()) return value.status();
  if (!value->has_value()) return Error(key, "missing (a number is required)");
  return **value;
}

absl::StatusOr<std::optional<double>> ObjectReader::OptionalNumber(absl::string_view key) const {
  if (!Has(key)) return std::optional<double>();
  const nlohmann::json& v = value_->at(std::string(key));
  if (!v.is_number()) return Error(key, absl::StrCat("expected a number, got ", TypeName(v)));
  const double d = v.get<double>();
  if (!std::isfinite(d)) return Error(key, "must be a finite number");
  return std::optional<double>(d);
}

absl::StatusOr<bool> ObjectReader::Bool(absl::string_view key, bool default_value) const {
  if (!Has(key)) return default_value;
  const nlohmann::json& v = value_->at(std::string(key));
  if (!v.is_boolean()) return Error(key, absl::StrCat("expected true or false, got ", TypeName(v)));
  return v.get<bool>();
}

absl::StatusOr<const nlohmann::json*> ObjectReader::Array(absl::string_view key) const {
  if (!Has(key)) return Error(key, "missing (an array is required)");
  return OptionalArray(key);
}

absl::StatusOr<const nlohmann::json*> ObjectReader::OptionalArray(absl::string_view key) const {
  if (!Has(key)) return static_cast<const nlohmann::json*>(nullptr);
  const nlohmann::json& v = value_->at(std::string(key));
  if (!v.is_array()) return Error(key, absl::StrCat("expected an array, got ", TypeName(v)));
  return &v;
}

}  // namespace forklane::json
