// -----------------------------------------------------------------------------
// File: movingai.cc
// -----------------------------------------------------------------------------
//
// Import of the MovingAI MAPF benchmark formats (Stern et al., "Multi-Agent
// Pathfinding: Definitions, Variants, and Benchmarks", SoCS 2019; format at
// https://movingai.com/benchmarks/formats.html). See docs/map-format.md.
//
// Errors read "<source>:<line>: <message>" (lines are 1-based), or
// "<source>: <message>" when no single line is at fault.
#include "core/map/movingai.h"

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "core/common/json_reader.h"
#include "core/common/status_macros.h"

namespace forklane::map {
namespace {

// Largest accepted width or height: far beyond every benchmark map (the
// largest, warehouse-20-40-10-2-2, is 340x164), so a bigger value means a
// corrupt header.
constexpr int kMaxSide = 10000;

bool IsFree(char c) { return c == '.' || c == 'G' || c == 'S'; }

// The lines of `text` without their line ending ("\n" or "\r\n") and
// trailing whitespace; lines[i] is line i + 1 of the file.
std::vector<absl::string_view> Lines(absl::string_view text) {
  std::vector<absl::string_view> lines = absl::StrSplit(text, '\n');
  for (absl::string_view& line : lines) line = absl::StripTrailingAsciiWhitespace(line);
  return lines;
}

absl::Status LineError(absl::string_view source, size_t line_index, absl::string_view message) {
  return absl::InvalidArgumentError(absl::StrCat(source, ":", line_index + 1, ": ", message));
}

// Reads header line `index` as "<keyword> <integer>" with 1 <= integer <= kMaxSide.
absl::StatusOr<int> ReadSize(const std::vector<absl::string_view>& lines, size_t index,
                             absl::string_view keyword, absl::string_view source) {
  const std::string expected = absl::StrCat("expected '", keyword, " <number>'");
  if (index >= lines.size()) {
    return LineError(source, index, absl::StrCat(expected, ", got the end of the file"));
  }
  const std::vector<absl::string_view> words =
      absl::StrSplit(lines[index], absl::ByAnyChar(" \t"), absl::SkipEmpty());
  int value = 0;
  if (words.size() != 2 || words[0] != keyword || !absl::SimpleAtoi(words[1], &value)) {
    return LineError(source, index, absl::StrCat(expected, ", got '", lines[index], "'"));
  }
  if (value < 1 || value > kMaxSide) {
    return LineError(source, index, absl::StrCat(keyword, " ", value, " is out of range (1..",
                                                 kMaxSide, ")"));
  }
  return value;
}

// One agent line of a .scen file, already split into its 9 fields.
absl::StatusOr<ScenarioAgent> ReadAgent(const std::vector<absl::string_view>& fields,
                                        size_t line_index, absl::string_view source,
                                        const WarehouseMap& map) {
  constexpr absl::string_view kNames[] = {"bucket", "map",    "width",  "height",
                                          "start x", "start y", "goal x", "goal y"};
  int numbers[8] = {};
  for (size_t i = 0; i < 8; ++i) {
    if (i == 1) continue;  // the map's file name
    if (!absl::SimpleAtoi(fields[i], &numbers[i])) {
      return LineError(source, line_index,
                       absl::StrCat(kNames[i], " '", fields[i], "' is not an integer"));
    }
  }
  ScenarioAgent agent;
  if (!absl::SimpleAtod(fields[8], &agent.optimal_length)) {
    return LineError(source, line_index,
                     absl::StrCat("optimal length '", fields[8], "' is not a number"));
  }
  const int width = numbers[2];
  const int height = numbers[3];
  agent.start_x = numbers[4];
  agent.start_y = numbers[5];
  agent.goal_x = numbers[6];
  agent.goal_y = numbers[7];
  if (width < 1 || height < 1) {
    return LineError(source, line_index,
                     absl::StrCat("map size ", width, "x", height, " is not positive"));
  }
  const GridInfo* grid = map.grid().has_value() ? &*map.grid() : nullptr;
  if (grid != nullptr && (width != grid->width || height != grid->height)) {
    return LineError(source, line_index,
                     absl::StrCat("map size ", width, "x", height, " differs from map '",
                                  map.name(), "', which is ", grid->width, "x", grid->height));
  }
  const std::pair<absl::string_view, std::pair<int, int>> cells[] = {
      {"start", {agent.start_x, agent.start_y}}, {"goal", {agent.goal_x, agent.goal_y}}};
  for (const auto& [what, cell] : cells) {
    const auto [x, y] = cell;
    if (x < 0 || y < 0 || x >= width || y >= height) {
      return LineError(source, line_index,
                       absl::StrCat(what, " cell (", x, ", ", y, ") is outside the ", width, "x",
                                    height, " grid"));
    }
    if (grid != nullptr && grid->NodeAt(x, y) == kNoNode) {
      return LineError(source, line_index,
                       absl::StrCat(what, " cell (", x, ", ", y, ") is blocked in map '",
                                    map.name(), "'"));
    }
  }
  return agent;
}

}  // namespace

absl::StatusOr<WarehouseMap> ParseMovingAiMap(absl::string_view text,
                                              absl::string_view source_name) {
  const std::vector<absl::string_view> lines = Lines(text);
  const std::vector<absl::string_view> type_words =
      absl::StrSplit(lines[0], absl::ByAnyChar(" \t"), absl::SkipEmpty());
  if (type_words.empty() || type_words[0] != "type") {
    return LineError(source_name, 0,
                     absl::StrCat("expected 'type <name>', got '", lines[0], "'"));
  }
  FL_ASSIGN_OR_RETURN(const int height, ReadSize(lines, 1, "height", source_name));
  FL_ASSIGN_OR_RETURN(const int width, ReadSize(lines, 2, "width", source_name));
  constexpr size_t kMapLine = 3;
  if (kMapLine >= lines.size() || absl::StripLeadingAsciiWhitespace(lines[kMapLine]) != "map") {
    return LineError(source_name, kMapLine,
                     absl::StrCat("expected 'map', got '",
                                  kMapLine < lines.size() ? lines[kMapLine] : "", "'"));
  }
  constexpr size_t kFirstRow = kMapLine + 1;
  std::vector<absl::string_view> rows(lines.begin() + kFirstRow, lines.end());
  while (!rows.empty() && rows.back().empty()) rows.pop_back();  // trailing empty lines
  if (rows.size() < static_cast<size_t>(height)) {
    return absl::InvalidArgumentError(absl::StrCat(source_name, ": expected ", height,
                                                   " grid rows after 'map', found ", rows.size()));
  }
  if (rows.size() > static_cast<size_t>(height)) {
    return LineError(source_name, kFirstRow + static_cast<size_t>(height),
                     absl::StrCat("unexpected text after the ", height, " grid rows"));
  }

  const auto w = static_cast<size_t>(width);
  const auto h = static_cast<size_t>(height);
  size_t free_cells = 0;
  for (size_t row = 0; row < h; ++row) {
    const absl::string_view cells = rows[row];
    if (cells.size() != w) {
      return LineError(source_name, kFirstRow + row,
                       absl::StrCat("grid row ", row, " has ", cells.size(), " cells, expected ",
                                    width));
    }
    for (char c : cells) free_cells += IsFree(c) ? 1 : 0;
  }
  if (free_cells == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(source_name, ": the grid has no free cell ('.', 'G' or 'S')"));
  }

  GridInfo grid;
  grid.width = width;
  grid.height = height;
  grid.cell_node.assign(w * h, kNoNode);
  std::vector<NodeSpec> nodes;
  nodes.reserve(free_cells);
  for (size_t row = 0; row < h; ++row) {
    const absl::string_view cells = rows[row];
    for (size_t col = 0; col < w; ++col) {
      if (!IsFree(cells[col])) continue;
      grid.cell_node[row * w + col] = static_cast<NodeIndex>(nodes.size());
      nodes.push_back(NodeSpec{absl::StrCat("x", col, "y", row), static_cast<double>(col),
                               static_cast<double>(row), NodeKind::kAisle});
    }
  }
  // Each free cell links to its free right and lower neighbours, so every
  // 4-connected adjacent pair gets exactly one two-way arc.
  std::vector<ArcSpec> arcs;
  arcs.reserve(2 * free_cells);
  const auto link = [&](NodeIndex from, size_t to_cell) {
    const NodeIndex to = grid.cell_node[to_cell];
    if (to == kNoNode) return;
    arcs.push_back(ArcSpec{nodes[from.index()].id, nodes[to.index()].id, 1.0, true, std::nullopt});
  };
  for (size_t row = 0; row < h; ++row) {
    for (size_t col = 0; col < w; ++col) {
      const NodeIndex here = grid.cell_node[row * w + col];
      if (here == kNoNode) continue;
      if (col + 1 < w) link(here, row * w + col + 1);
      if (row + 1 < h) link(here, (row + 1) * w + col);
    }
  }

  absl::StatusOr<WarehouseMap> map =
      WarehouseMap::Create(std::filesystem::path(std::string(source_name)).stem().string(),
                           std::move(nodes), std::move(arcs), {});
  if (!map.ok()) {
    return absl::Status(map.status().code(),
                        absl::StrCat(source_name, ": ", map.status().message()));
  }
  map->set_grid(std::move(grid));
  return map;
}

absl::StatusOr<WarehouseMap> LoadMovingAiMap(const std::string& path) {
  FL_ASSIGN_OR_RETURN(const std::string text, json::ReadFile(path));
  return ParseMovingAiMap(text, path);
}

absl::StatusOr<std::vector<ScenarioAgent>> ParseMovingAiScen(absl::string_view text,
                                                             absl::string_view source_name,
                                                             const WarehouseMap& map) {
  const std::vector<absl::string_view> lines = Lines(text);
  const std::vector<absl::string_view> version =
      absl::StrSplit(lines[0], absl::ByAnyChar(" \t"), absl::SkipEmpty());
  if (version.size() != 2 || version[0] != "version" ||
      (version[1] != "1" && version[1] != "1.0")) {
    return LineError(source_name, 0, absl::StrCat("expected 'version 1', got '", lines[0], "'"));
  }
  std::vector<ScenarioAgent> agents;
  agents.reserve(lines.size() - 1);
  for (size_t i = 1; i < lines.size(); ++i) {
    if (absl::StripLeadingAsciiWhitespace(lines[i]).empty()) continue;
    // Fields are tab-separated; a line without tabs may use spaces.
    const bool tabs = absl::StrContains(lines[i], '\t');
    std::vector<absl::string_view> fields =
        tabs ? std::vector<absl::string_view>(absl::StrSplit(lines[i], '\t'))
             : std::vector<absl::string_view>(absl::StrSplit(lines[i], ' ', absl::SkipEmpty()));
    if (fields.size() != 9) {
      return LineError(source_name, i,
                       absl::StrCat("expected 9 fields (bucket, map, width, height, start x, "
                                    "start y, goal x, goal y, optimal length), got ",
                                    fields.size()));
    }
    for (absl::string_view& field : fields) field = absl::StripAsciiWhitespace(field);
    FL_ASSIGN_OR_RETURN(ScenarioAgent agent, ReadAgent(fields, i, source_name, map));
    agents.push_back(agent);
  }
  return agents;
}

absl::StatusOr<std::vector<ScenarioAgent>> LoadMovingAiScen(const std::string& path,
                                                            const WarehouseMap& map) {
  FL_ASSIGN_OR_RETURN(const std::string text, json::ReadFile(path));
  return ParseMovingAiScen(text, path, map);
}

}  // namespace forklane::map
