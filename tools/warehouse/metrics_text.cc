// Prometheus text exposition: samples and sums (see metrics_text.h).
#include "tools/warehouse/metrics_text.h"

#include <limits>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"

namespace forklane::warehouse {
namespace {

// Reads the label set that starts at `line[0]` ('{') into `labels` and
// returns the index just past its '}', or npos when it is malformed. Label
// values are quoted and may hold '}', ',' and escaped quotes.
size_t ReadLabels(absl::string_view line, std::map<std::string, std::string>& labels) {
  size_t i = 1;
  while (true) {
    while (i < line.size() && (line[i] == ' ' || line[i] == ',')) ++i;
    if (i >= line.size()) return absl::string_view::npos;
    if (line[i] == '}') return i + 1;
    const size_t eq = line.find('=', i);
    if (eq == absl::string_view::npos || eq + 1 >= line.size() || line[eq + 1] != '"') return absl::string_view::npos;
    const std::string key(absl::StripAsciiWhitespace(line.substr(i, eq - i)));
    std::string value;
    size_t j = eq + 2;
    for (; j < line.size() && line[j] != '"'; ++j) {
      if (line[j] == '\\' && j + 1 < line.size()) {
        ++j;
        value += line[j] == 'n' ? '\n' : line[j];
      } else {
        value += line[j];
      }
    }
    if (j >= line.size()) return absl::string_view::npos;
    labels[key] = std::move(value);
    i = j + 1;
  }
}

bool ReadValue(absl::string_view number, double& value) {
  if (number == "+Inf") {
    value = std::numeric_limits<double>::infinity();
    return true;
  }
  if (number == "-Inf") {
    value = -std::numeric_limits<double>::infinity();
    return true;
  }
  if (number == "NaN") {
    value = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  return absl::SimpleAtod(number, &value);
}

}  // namespace

std::vector<MetricSample> ParseMetrics(absl::string_view exposition) {
  std::vector<MetricSample> out;
  for (absl::string_view line : absl::StrSplit(exposition, '\n')) {
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line[0] == '#') continue;
    MetricSample s;
    const size_t end = line.find_first_of("{ \t");
    if (end == absl::string_view::npos || end == 0) continue;
    s.name = std::string(line.substr(0, end));
    absl::string_view rest = line.substr(end);
    if (rest[0] == '{') {
      const size_t close = ReadLabels(rest, s.labels);
      if (close == absl::string_view::npos) continue;
      rest = rest.substr(close);
    }
    // "<value>" or "<value> <timestamp>".
    rest = absl::StripLeadingAsciiWhitespace(rest);
    if (!ReadValue(rest.substr(0, rest.find_first_of(" \t")), s.value)) continue;
    out.push_back(std::move(s));
  }
  return out;
}

std::optional<double> SumMetric(const std::vector<MetricSample>& samples, absl::string_view name,
                                const std::map<std::string, std::string>& match) {
  std::optional<double> sum;
  for (const MetricSample& s : samples) {
    if (s.name != name) continue;
    bool ok = true;
    for (const auto& [k, v] : match) {
      const auto it = s.labels.find(k);
      ok = ok && it != s.labels.end() && it->second == v;
    }
    if (ok) sum = sum.value_or(0.0) + s.value;
  }
  return sum;
}

std::optional<double> SumMetric(absl::string_view exposition, absl::string_view name) {
  return SumMetric(ParseMetrics(exposition), name);
}

}  // namespace forklane::warehouse
