#pragma once
// Numbers as the study libraries and the command print them, in one place: messages,
// labels and terminal texts each asked for their own precision with their own snprintf.
#include <string>

namespace dmpc::study {

// Significant digits for format_number: kShortest is the shortest text that reads back
// as the same double ("0.1", "1e+300", "nan"), an integer-valued one below 1e18 in full
// ("100000000000000000", not "1e+17"); any other value n is printf's "%.ng" (6: "0.333333").
inline constexpr int kShortest = 0;
std::string format_number(double v, int significant = kShortest);
// `decimals` digits after the point, printf's "%.nf" ("29.80" for 2).
std::string format_fixed(double v, int decimals);

}  // namespace dmpc::study
