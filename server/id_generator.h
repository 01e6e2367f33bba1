// Server-generated ids for clips and graphs: 12 characters of [a-z0-9]
// (api::IsValidId), ~62 bits of randomness from std::random_device. Thread-safe.
#pragma once

#include <string>

namespace mg::server {

std::string NewId();

}  // namespace mg::server
