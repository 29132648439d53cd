// Parsing of `key = value` settings shared by the trainer's jobs: each throws
// std::runtime_error "key: ..." for a malformed or out-of-range value.
#pragma once

#include <cstdint>
#include <string>

namespace dodont::checkpoint {

int64_t parse_int(const std::string& key, const std::string& v);
double parse_double(const std::string& key, const std::string& v);
// An integer in [1, 2^30].
int positive_int(const std::string& key, const std::string& v);

}  // namespace dodont::checkpoint
