// Prometheus text exposition: sum of one metric's samples (see metrics_text.h).
#include "tools/warehouse/metrics_text.h"

#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"

namespace forklane::warehouse {
namespace {

// The index just past the label set that starts at `line[open]` ('{'), or
// npos when it is not closed. Label values are quoted and may contain '}'
// and escaped quotes.
size_t SkipLabels(absl::string_view line, size_t open) {
  bool quoted = false;
  for (size_t i = open + 1; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        quoted = false;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == '}') {
      return i + 1;
    }
  }
  return absl::string_view::npos;
}

}  // namespace

std::optional<double> SumMetric(absl::string_view exposition, absl::string_view name) {
  std::optional<double> sum;
  for (absl::string_view line : absl::StrSplit(exposition, '\n')) {
    line = absl::StripLeadingAsciiWhitespace(line);
    if (line.empty() || line[0] == '#' || !absl::ConsumePrefix(&line, name)) continue;
    size_t rest = 0;
    if (!line.empty() && line[0] == '{') {
      rest = SkipLabels(line, 0);
      if (rest == absl::string_view::npos) continue;
    } else if (line.empty() || (line[0] != ' ' && line[0] != '\t')) {
      continue;  // another metric whose name starts with `name`
    }
    // "<value>" or "<value> <timestamp>".
    absl::string_view value = absl::StripLeadingAsciiWhitespace(line.substr(rest));
    value = value.substr(0, value.find_first_of(" \t"));
    double v = 0.0;
    if (!absl::SimpleAtod(value, &v)) continue;
    sum = sum.value_or(0.0) + v;
  }
  return sum;
}

}  // namespace forklane::warehouse
