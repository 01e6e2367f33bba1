// Numbers as text for messages, reports and the CLI, through fmt (libfmt-dev). Each
// gives the same characters as the printf conversion it names (glibc, "C" locale:
// fmt ignores the locale).
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <string>

namespace mg::core {

// `v` with `significant` significant digits, trailing zeros dropped, exponent form for
// very large or small magnitudes: printf "%.<significant>g" (also what std::ostream
// prints with that precision; its default precision is 6). "inf", "-inf", "nan".
inline std::string General(double v, int significant = 6) { return fmt::format("{:.{}g}", v, significant); }

// `v` with exactly `digits` digits after the point: printf "%.<digits>f".
inline std::string Fixed(double v, int digits) { return fmt::format("{:.{}f}", v, digits); }

// A fraction in [0, 1] as a whole percentage: 0.256 -> "26%" (printf "%.0f%%" of 100 v).
inline std::string Percent(double fraction) { return fmt::format("{:.0f}%", 100 * fraction); }

// A 64-bit value as 16 lower-case hex digits, zero-padded: printf "%016" PRIx64.
inline std::string Hex64(uint64_t v) { return fmt::format("{:016x}", v); }

}  // namespace mg::core
