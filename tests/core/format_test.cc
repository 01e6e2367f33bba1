// core/format.h: fmt gives the characters of the printf conversions it replaced (the
// messages, reports and CLI text kept their numbers byte for byte).
#include "core/format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace mg::core {
namespace {

std::string Printf(const char* format, double v) {
  char buf[512];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

TEST(FormatTest, SameTextAsPrintf) {
  std::vector<double> values = {0.0, -0.0, 0.5, 1.5, 2.5, -0.5, 0.125, 1e-5, 1e-4, 123456.0, 1234567.0, 1e16, 1e21,
                                5e-324, 0.1, 1.0 / 3, 99.5, 0.995, 0.9995, 999999.5, 0.045, 0.0045,
                                std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                                std::nan("")};
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-1000, 1000);
  for (int i = 0; i < 20000; ++i) values.push_back(i % 2 ? u(rng) : std::round(u(rng) * 1000) / std::pow(10, i % 7));
  for (double v : values) {
    EXPECT_EQ(General(v), Printf("%g", v)) << v;
    EXPECT_EQ(General(v, 4), Printf("%.4g", v)) << v;
    EXPECT_EQ(General(v, 10), Printf("%.10g", v)) << v;
    EXPECT_EQ(Fixed(v, 0), Printf("%.0f", v)) << v;
    EXPECT_EQ(Fixed(v, 3), Printf("%.3f", v)) << v;
    EXPECT_EQ(Percent(v / 1000), Printf("%.0f%%", 100 * (v / 1000))) << v;
  }
  EXPECT_EQ(General(0.25), "0.25");
  EXPECT_EQ(General(1e-5), "1e-05");
  EXPECT_EQ(Fixed(2.5, 0), "2");  // ties to even, as printf
  EXPECT_EQ(Percent(0.256), "26%");
  EXPECT_EQ(Hex64(0xabcULL), "0000000000000abc");
}

}  // namespace
}  // namespace mg::core
