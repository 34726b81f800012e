// -----------------------------------------------------------------------------
// File: json_reader.h
// -----------------------------------------------------------------------------
//
// Strict reading of JSON input files, shared by the map, task and plan
// formats so that they all report errors the same way:
//   "FILE:LINE:COLUMN: syntax error ..." for malformed JSON, and
//   "FILE: nodes[3].x: expected a number, got string" for bad content.
// nlohmann::json throws; everything here catches and returns absl::Status
// (kInvalidArgument), so callers never see an exception.
#ifndef FORKLANE_CORE_COMMON_JSON_READER_H_
#define FORKLANE_CORE_COMMON_JSON_READER_H_

#include <initializer_list>
#include <optional>
#include <string>
#include "absl/strings/string_view.h"

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "nlohmann/json.hpp"

namespace forklane::json {

// Parses `text`; a syntax error names `source_name`, the line and the column.
absl::StatusOr<nlohmann::json> Parse(absl::string_view text, absl::string_view source_name);

// Reads a whole file; kNotFound naming the path when it cannot be opened.
absl::StatusOr<std::string> ReadFile(const std::string& path);

// A view of one JSON object at a path such as "nodes[3]", for typed access
// with precise error messages. Errors are kInvalidArgument and read
// "<source>: <path>.<key>: <what is wrong>".
class ObjectReader {
 public:
  // kInvalidArgument when `value` is not an object.
  static absl::StatusOr<ObjectReader> Make(const nlohmann::json& value, std::string source,
                                           std::string path);

  // Rejects keys not in `allowed` (catches typos such as "lenght").
  absl::Status CheckKeys(std::initializer_list<absl::string_view> allowed) const;

  bool Has(absl::string_view key) const;
  absl::StatusOr<std::string> String(absl::string_view key) const;  // required, non-empty
  absl::StatusOr<std::optional<std::string>> OptionalString(absl::string_view key) const;
  absl::StatusOr<double> Number(absl::string_view key) const;  // required, finite
  absl::StatusOr<std::optional<double>> OptionalNumber(absl::string_view key) const;
  absl::StatusOr<bool> Bool(absl::string_view key, bool default_value) const;
  // Required array (empty allowed); the returned pointer stays valid as long
  // as the parsed document does.
  absl::StatusOr<const nlohmann::json*> Array(absl::string_view key) const;
  absl::StatusOr<const nlohmann::json*> OptionalArray(absl::string_view key) const;  // null if absent

  // "<source>: <path>.<key>: <message>"
  absl::Status Error(absl::string_view key, absl::string_view message) const;
  // "<source>: <path>: <message>"
  absl::Status Error(absl::string_view message) const;
  const std::string& path() const { return path_; }
  const std::string& source() const { return source_; }

 private:
  ObjectReader(const nlohmann::json& value, std::string source, std::string path)
      : value_(&value), source_(std::move(source)), path_(std::move(path)) {}
  std::string KeyPath(absl::string_view key) const;

  const nlohmann::json* value_;
  std::string source_;
  std::string path_;
};

// The JSON type name of `value` ("string", "number", "object", ...).
absl::string_view TypeName(const nlohmann::json& value);

}  // namespace forklane::json

#endif  // FORKLANE_CORE_COMMON_JSON_READER_H_
