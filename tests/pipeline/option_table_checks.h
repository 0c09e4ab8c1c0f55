// Checks every job's option table must pass (pipeline/option_table.h): its
// integer ranges are the library's own, and its defaults round trip.
#ifndef SKINFIT_TESTS_PIPELINE_OPTION_TABLE_CHECKS_H_
#define SKINFIT_TESTS_PIPELINE_OPTION_TABLE_CHECKS_H_

#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <string>

#include "pipeline/option_table.h"

namespace skinfit {
namespace testing {

// Every integer option of `table`: its ends pass O::IsValid, one past each
// end fails it (set past the table's own check); returns how many ends.
template <typename O>
int CheckIntegerRanges(const OptionTable<O>& table, const std::set<std::string>& unchecked,
                       const std::function<void(O*)>& prepare = nullptr) {
  int checked = 0;
  for (const JobOption<O>& o : table.options()) {
    if (o.type != OptionType::kInteger && o.type != OptionType::kCountOrAuto) continue;
    if (unchecked.count(o.name)) continue;
    for (double end : {o.min, o.max}) {
      O opts;
      if (prepare) prepare(&opts);
      EXPECT_EQ(table.Set(o, OptionValue::Integer(static_cast<long long>(end)), o.name, &opts), "") << o.name;
      std::string error;
      EXPECT_TRUE(opts.IsValid(&error)) << o.name << " = " << end << ": " << error;
      const long long past = static_cast<long long>(end == o.min ? end - 1 : end + 1);
      O bad;
      if (prepare) prepare(&bad);
      EXPECT_NE(table.Set(o, OptionValue::Integer(past), o.name, &bad), "") << o.name << " = " << past;
      o.set(OptionValue::Integer(past), &bad);
      EXPECT_FALSE(bad.IsValid(&error)) << o.name << " = " << past << " passed IsValid";
      ++checked;
    }
  }
  return checked;
}

// Setting every option to its default text changes no option.
template <typename O>
void CheckDefaultsRoundTrip(const OptionTable<O>& table) {
  const O defaults;
  std::string error;
  EXPECT_TRUE(defaults.IsValid(&error)) << error;
  for (const JobOption<O>& o : table.options()) {
    O opts;
    ASSERT_EQ(table.Set(o, OptionValue::CommandLine(o.Default()), o.LongFlag(), &opts), "") << o.name;
    for (const JobOption<O>& other : table.options()) EXPECT_EQ(other.get(opts), other.get(defaults)) << o.name;
  }
}

}  // namespace testing
}  // namespace skinfit

#endif  // SKINFIT_TESTS_PIPELINE_OPTION_TABLE_CHECKS_H_
