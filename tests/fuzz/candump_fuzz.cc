// libFuzzer target: any text, line by line, through the candump log parser that dodont-run
// --replay reads: a record, a skipped line or one error, never a crash or an overflowing
// timestamp (12-digit seconds once overflowed the nanosecond stamp).
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "can/candump_log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  while (!text.empty()) {
    const size_t nl = text.find('\n');
    const std::string_view line = text.substr(0, nl);
    dodont::can::CandumpRecord r;
    std::string error;
    const auto res = dodont::can::parse_candump_line(line, &r, &error);
    if (res == dodont::can::ParseResult::kRecord && (r.wall_ns < 0 || r.frame.len > 64))
      std::abort();
    if (res == dodont::can::ParseResult::kError && error.empty()) std::abort();
    if (nl == std::string_view::npos) break;
    text.remove_prefix(nl + 1);
  }
  return 0;
}
