#include <gtest/gtest.h>

#include <limits>

#include "ntk_sac/support/duration.h"

namespace ntk_sac::support {
namespace {

TEST(FormatDuration, HoursMinutesSecondsRoundedDown) {
  EXPECT_EQ(format_duration(0), "0h00m00s");
  EXPECT_EQ(format_duration(59.99), "0h00m59s");
  EXPECT_EQ(format_duration(3725.9), "1h02m05s");
  EXPECT_EQ(format_duration(100 * 3600 + 61), "100h01m01s");  // no wrap at a day
}

TEST(FormatDuration, UnknownWhenNegativeOrNotFinite) {
  EXPECT_EQ(format_duration(-1), "unknown");
  EXPECT_EQ(format_duration(std::numeric_limits<double>::infinity()), "unknown");
  EXPECT_EQ(format_duration(std::numeric_limits<double>::quiet_NaN()), "unknown");
}

TEST(FormatDuration, HugeValuesStayDefined) { EXPECT_EQ(format_duration(1e300), "888888h53m20s"); }

}  // namespace
}  // namespace ntk_sac::support
