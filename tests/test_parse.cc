// common/parse.h: whole-text parses with the full range checked, and the message pieces.
#include "common/parse.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

#include "tests/expect_error.h"

namespace pnpbench {
namespace {

// The parsers throw std::invalid_argument; any other exception fails the test.
std::string error_of(const std::function<void()>& f) { return testing::error_of<std::invalid_argument>(f); }

TEST(Parse, IntegerAcceptsTheWholeRangeAndNothingElse) {
  EXPECT_EQ(parse_integer("-7", "k", -10, 10), -7);
  EXPECT_EQ(parse_integer("9223372036854775807", "k", 0, INT64_MAX), INT64_MAX);
  EXPECT_EQ(error_of([] { parse_integer("2147483648", "cluster index", 0, INT32_MAX); }),
            "cluster index 2147483648 is out of range (allowed: 0 to 2147483647)");
  EXPECT_EQ(error_of([] { parse_integer("99999999999999999999", "k", 0, 5); }),
            "k 99999999999999999999 is out of range (allowed: 0 to 5)");
  for (const char* bad : {"", " 3", "3 ", "3.0", "0x10", "1e3", "nan", "+"})
    EXPECT_NE(error_of([bad] { parse_integer(bad, "k", -100, 100000); }).find("is not an integer"),
              std::string::npos)
        << bad;
}

TEST(Parse, UnsignedCoversSeeds) {
  EXPECT_EQ(parse_unsigned("18446744073709551615", "seed"), UINT64_MAX);
  EXPECT_NE(error_of([] { parse_unsigned("18446744073709551616", "seed"); }).find("out of range"),
            std::string::npos);
  // strtoull would wrap "-1" to UINT64_MAX.
  EXPECT_NE(error_of([] { parse_unsigned("-1", "seed"); }).find("not an unsigned integer"),
            std::string::npos);
}

TEST(Parse, RealRefusesOverflowAndTrailingText) {
  EXPECT_EQ(parse_real("2.5", "x"), 2.5);
  EXPECT_TRUE(std::isnan(parse_real("nan", "x")));
  EXPECT_EQ(parse_real("1e-320", "x") > 0, true);  // a subnormal is a value, not an overflow
  EXPECT_NE(error_of([] { parse_real("1e999", "x"); }).find("beyond the range of a double"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_real("1.5px", "x"); }).find("is not a number"), std::string::npos);
  EXPECT_EQ(error_of([] { parse_real("-5", "val_noise_px", 0, 1000); }),
            "val_noise_px -5 is out of range (allowed: 0 to 1000)");
  EXPECT_NE(error_of([] { parse_real("nan", "x", 0, 1); }).find("out of range"), std::string::npos);
}

TEST(Parse, MessagesStayShort) {
  const std::string huge(1000000, '7');
  const std::string e = error_of([&] { parse_real(huge + "x", "fx"); });
  EXPECT_LT(e.size(), 200u) << e.substr(0, 300);
  EXPECT_NE(e.find("(1000001 characters)"), std::string::npos);
  EXPECT_EQ(plain_number(std::numeric_limits<double>::max()), "1.797693135e+308");
  // Control characters are escaped: a message stays one line.
  EXPECT_EQ(quoted_excerpt("a\nb\x01\t"), "'a\\nb\\x01\\t'");
  EXPECT_EQ(integer_range_message("k", "9", 0, INT64_MAX),
            "k 9 is out of range (allowed: 0 to 9223372036854775807)");
  EXPECT_EQ(plain_number(0.25), "0.25");
}

TEST(Parse, ControlCharacterErrorNamesTheFirstOne) {
  EXPECT_EQ(control_character_error("ransac-epnp", "a solver name"), "");
  EXPECT_EQ(control_character_error("a\tb\n", "a solver name"),
            "holds a control character ('\\t'): a solver name is one line of printable characters");
  EXPECT_NE(control_character_error(std::string("x\x7f"), "a name"), "");
  EXPECT_EQ(control_character_error("caf\xc3\xa9", "a name"), "");  // UTF-8 bytes are printable
}

TEST(Parse, DurationsAsProgressLinesPrintThem) {
  EXPECT_EQ(format_duration(0), "0s");
  EXPECT_EQ(format_duration(59.4), "59s");
  EXPECT_EQ(format_duration(187), "3m07s");
  EXPECT_EQ(format_duration(7500), "2h05m");
  EXPECT_EQ(format_duration(-1), "?");
  EXPECT_EQ(format_duration(std::numeric_limits<double>::infinity()), "?");
  EXPECT_EQ(format_duration(std::numeric_limits<double>::quiet_NaN()), "?");
  EXPECT_NE(format_duration(1e300), "?");  // huge but finite: no overflow
}

}  // namespace
}  // namespace pnpbench
