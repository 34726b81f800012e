// Reading a service's /metrics over HTTP and linting it with promtool
// (Debian's prometheus package), for the service tests.
#ifndef FORKLANE_TESTS_TESTING_METRICS_CHECK_H_
#define FORKLANE_TESTS_TESTING_METRICS_CHECK_H_

#include <cstdio>
#include <string>

#include "httplib.h"
#include "tests/testing/process.h"

namespace forklane::testing {

// The text of GET /metrics on 127.0.0.1:`port`; empty when it fails.
inline std::string ScrapeMetrics(int port) {
  httplib::Client client("127.0.0.1", port);
  httplib::Result res = client.Get("/metrics");
  return res && res->status == 200 ? res->body : "";
}

// `promtool check metrics` on an exposition; exit code 0 means it passes.
inline CommandResult PromtoolCheckMetrics(const std::string& promtool, const std::string& text,
                                          const std::string& scratch_path) {
  FILE* f = fopen(scratch_path.c_str(), "w");
  if (f == nullptr) return {-1, "cannot write " + scratch_path};
  fputs(text.c_str(), f);
  fclose(f);
  return RunCommand(promtool + " check metrics < " + scratch_path);
}

}  // namespace forklane::testing

#endif  // FORKLANE_TESTS_TESTING_METRICS_CHECK_H_
