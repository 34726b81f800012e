// -----------------------------------------------------------------------------
// File: map_json.cc
// -----------------------------------------------------------------------------
//
// Reading and writing the JSON map format documented in docs/map-format.md.
// This layer checks the shape of the document (fields, types, kind names) and
// reports errors with the JSON path ("nodes[2].kind"); the semantic checks
// (unique ids, arcs between existing nodes, positive lengths, reachable
// stations) are WarehouseMap::Create's, whose messages get the source name
// prepended so that every error names the file.
#include "core/map/map_json.h"

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/string_view.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"
#include "core/map/movingai.h"
#include "nlohmann/json.hpp"

namespace forklane::map {
namespace {

constexpr NodeKind kAllNodeKinds[] = {NodeKind::kAisle,     NodeKind::kIntersection,
                                      NodeKind::kShelf,     NodeKind::kUnloading,
                                      NodeKind::kDepot,     NodeKind::kCharger};
constexpr StationKind kAllStationKinds[] = {StationKind::kLoading, StationKind::kUnloading,
                                            StationKind::kDepot, StationKind::kCharger};

// The elements of `array` (the value of `key`; null when absent), each read
// by `read` with a reader whose path is "key[i]"; stops at the first error.
template <typename Spec>
absl::StatusOr<std::vector<Spec>> ReadAll(const nlohmann::json* array, absl::string_view source,
                                          absl::string_view key,
                                          absl::StatusOr<Spec> (*read)(const json::ObjectReader&)) {
  std::vector<Spec> specs;
  if (array == nullptr) return specs;
  specs.reserve(array->size());
  for (const nlohmann::json& element : *array) {
    FL_ASSIGN_OR_RETURN(const json::ObjectReader reader,
                        json::ObjectReader::Make(element, std::string(source),
                                                 absl::StrCat(key, "[", specs.size(), "]")));
    FL_ASSIGN_OR_RETURN(Spec spec, read(reader));
    specs.push_back(std::move(spec));
  }
  return specs;
}

absl::StatusOr<NodeSpec> ReadNode(const json::ObjectReader& reader) {
  FL_RETURN_IF_ERROR(reader.CheckKeys({"id", "x", "y", "kind"}));
  NodeSpec node;
  FL_ASSIGN_OR_RETURN(node.id, reader.String("id"));
  FL_ASSIGN_OR_RETURN(node.x, reader.Number("x"));
  FL_ASSIGN_OR_RETURN(node.y, reader.Number("y"));
  FL_ASSIGN_OR_RETURN(std::optional<std::string> kind, reader.OptionalString("kind"));
  if (kind.has_value()) {
    const std::optional<NodeKind> parsed = ParseNodeKind(*kind);
    if (!parsed.has_value()) {
      std::vector<absl::string_view> names;
      for (NodeKind k : kAllNodeKinds) names.push_back(NodeKindName(k));
      return reader.Error("kind", absl::StrCat("unknown node kind '", *kind,
                                               "' (expected one of: ", absl::StrJoin(names, ", "),
                                               ")"));
    }
    node.kind = *parsed;
  }
  return node;
}

absl::StatusOr<ArcSpec> ReadArc(const json::ObjectReader& reader) {
  FL_RETURN_IF_ERROR(reader.CheckKeys({"from", "to", "length", "two_way", "speed_limit"}));
  ArcSpec arc;
  FL_ASSIGN_OR_RETURN(arc.from, reader.String("from"));
  FL_ASSIGN_OR_RETURN(arc.to, reader.String("to"));
  FL_ASSIGN_OR_RETURN(arc.length, reader.OptionalNumber("length"));
  FL_ASSIGN_OR_RETURN(arc.two_way, reader.Bool("two_way", true));
  FL_ASSIGN_OR_RETURN(arc.speed_limit, reader.OptionalNumber("speed_limit"));
  return arc;
}

absl::StatusOr<StationSpec> ReadStation(const json::ObjectReader& reader) {
  FL_RETURN_IF_ERROR(reader.CheckKeys({"id", "node", "kind", "heading_deg"}));
  StationSpec station;
  FL_ASSIGN_OR_RETURN(station.id, reader.String("id"));
  FL_ASSIGN_OR_RETURN(station.node, reader.String("node"));
  FL_ASSIGN_OR_RETURN(const std::string kind, reader.String("kind"));
  const std::optional<StationKind> parsed = ParseStationKind(kind);
  if (!parsed.has_value()) {
    std::vector<absl::string_view> names;
    for (StationKind k : kAllStationKinds) names.push_back(StationKindName(k));
    return reader.Error("kind", absl::StrCat("unknown station kind '", kind,
                                             "' (expected one of: ", absl::StrJoin(names, ", "),
                                             ")"));
  }
  station.kind = *parsed;
  FL_ASSIGN_OR_RETURN(station.heading_deg, reader.OptionalNumber("heading_deg"));
  return station;
}

// Output keeps keys in insertion order (ordered_json), so every object reads
// in the order of docs/map-format.md.
using Json = nlohmann::ordered_json;

// Compact JSON for one value. The replace handler makes dump() total: a
// string that is not valid UTF-8 (possible only in a map built in code) is
// written with U+FFFD instead of throwing.
std::string Dump(const Json& value) {
  return value.dump(-1, ' ', false, Json::error_handler_t::replace);
}

// An array of flat objects, one object a line: `{"id": "n1", "x": 0.0}`.
std::string ArrayOfLines(const Json& array) {
  if (array.empty()) return "[]";
  std::string out = "[";
  const char* separator = "\n    ";
  for (const Json& object : array) {
    absl::StrAppend(&out, separator, "{");
    const char* field_separator = "";
    for (const auto& item : object.items()) {
      absl::StrAppend(&out, field_separator, Dump(Json(item.key())), ": ", Dump(item.value()));
      field_separator = ", ";
    }
    absl::StrAppend(&out, "}");
    separator = ",\n    ";
  }
  absl::StrAppend(&out, "\n  ]");
  return out;
}

}  // namespace

absl::StatusOr<WarehouseMap> ParseMapJson(absl::string_view json_text,
                                          absl::string_view source_name) {
  FL_ASSIGN_OR_RETURN(const nlohmann::json doc, json::Parse(json_text, source_name));
  FL_ASSIGN_OR_RETURN(const json::ObjectReader top,
                      json::ObjectReader::Make(doc, std::string(source_name), ""));
  FL_RETURN_IF_ERROR(top.CheckKeys({"name", "description", "nodes", "arcs", "stations"}));

  FL_ASSIGN_OR_RETURN(const std::optional<std::string> name, top.OptionalString("name"));
  // Read only to type-check it: a description is for people.
  FL_RETURN_IF_ERROR(top.OptionalString("description").status());
  FL_ASSIGN_OR_RETURN(const nlohmann::json* node_array, top.Array("nodes"));
  FL_ASSIGN_OR_RETURN(const nlohmann::json* arc_array, top.Array("arcs"));
  FL_ASSIGN_OR_RETURN(const nlohmann::json* station_array, top.OptionalArray("stations"));

  FL_ASSIGN_OR_RETURN(std::vector<NodeSpec> nodes,
                      ReadAll(node_array, source_name, "nodes", &ReadNode));
  FL_ASSIGN_OR_RETURN(std::vector<ArcSpec> arcs, ReadAll(arc_array, source_name, "arcs", &ReadArc));
  FL_ASSIGN_OR_RETURN(std::vector<StationSpec> stations,
                      ReadAll(station_array, source_name, "stations", &ReadStation));

  // The name defaults to the file name without directory and extension.
  std::string map_name = name.has_value()
                             ? *name
                             : std::filesystem::path(std::string(source_name)).stem().string();
  absl::StatusOr<WarehouseMap> map = WarehouseMap::Create(
      std::move(map_name), std::move(nodes), std::move(arcs), std::move(stations));
  if (!map.ok()) {
    return absl::Status(map.status().code(),
                        absl::StrCat(source_name, ": ", map.status().message()));
  }
  return map;
}

absl::StatusOr<WarehouseMap> LoadMapJson(const std::string& path) {
  FL_ASSIGN_OR_RETURN(const std::string text, json::ReadFile(path));
  return ParseMapJson(text, path);
}

std::string MapToJson(const WarehouseMap& map) {
  Json nodes = Json::array();
  for (const Node& node : map.nodes()) {
    nodes.push_back(Json{{"id", node.id},
                         {"x", node.x},
                         {"y", node.y},
                         {"kind", std::string(NodeKindName(node.kind))}});
  }
  Json arcs = Json::array();
  for (const Arc& arc : map.arcs()) {
    Json entry{{"from", map.node(arc.from).id},
               {"to", map.node(arc.to).id},
               {"length", arc.length},
               {"two_way", arc.two_way}};
    if (arc.speed_limit.has_value()) entry["speed_limit"] = *arc.speed_limit;
    arcs.push_back(std::move(entry));
  }
  Json stations = Json::array();
  for (const Station& station : map.stations()) {
    Json entry{{"id", station.id},
               {"node", map.node(station.node).id},
               {"kind", std::string(StationKindName(station.kind))}};
    if (station.heading_deg.has_value()) entry["heading_deg"] = *station.heading_deg;
    stations.push_back(std::move(entry));
  }
  return absl::StrCat("{\n  \"name\": ", Dump(Json(map.name())),
                      ",\n  \"nodes\": ", ArrayOfLines(nodes),
                      ",\n  \"arcs\": ", ArrayOfLines(arcs),
                      ",\n  \"stations\": ", ArrayOfLines(stations), "\n}\n");
}

absl::StatusOr<WarehouseMap> LoadMapFile(const std::string& path) {
  if (absl::EndsWith(path, ".map")) return LoadMovingAiMap(path);
  return LoadMapJson(path);
}

}  // namespace forklane::map
