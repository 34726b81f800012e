// -----------------------------------------------------------------------------
// File: map_json.h
// -----------------------------------------------------------------------------
//
// The JSON map format (docs/map-format.md). Loading is all-or-nothing: any
// error yields a Status and no map.
#ifndef FORKLANE_CORE_MAP_MAP_JSON_H_
#define FORKLANE_CORE_MAP_MAP_JSON_H_

#include <string>
#include "absl/strings/string_view.h"

#include "absl/status/statusor.h"
#include "core/map/warehouse_map.h"

namespace forklane::map {

// Parses a map from JSON text. Every error message starts with `source_name`
// (a file name) and names the offending item; all are kInvalidArgument:
// malformed JSON (with line and column), a missing, ill-typed or unknown
// field, an unknown kind, and every violation of WarehouseMap's invariants.
absl::StatusOr<WarehouseMap> ParseMapJson(absl::string_view json_text, absl::string_view source_name);

// Reads and parses `path`; kNotFound when the file cannot be read.
absl::StatusOr<WarehouseMap> LoadMapJson(const std::string& path);

// Serializes a map in the same format (ParseMapJson(MapToJson(m)) == m).
std::string MapToJson(const WarehouseMap& map);

// Reads `path` as a MovingAI grid when it ends in ".map", else as JSON.
absl::StatusOr<WarehouseMap> LoadMapFile(const std::string& path);

}  // namespace forklane::map

#endif  // FORKLANE_CORE_MAP_MAP_JSON_H_
