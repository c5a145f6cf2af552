#pragma once
// The one CSV writer of dmpcsim (sweep results, event-log export): RFC 4180 quoting (a
// field with a comma, quote or line break is quoted, quotes doubled), "\n" line ends, and
// numbers in the shortest decimal form that reads back as the same double
// (std::to_chars), a missing number (NaN) as an empty field.
#include <string>
#include <string_view>
#include <vector>

namespace dmpc::study {

// Shortest round-trip decimal of `v`; "" for NaN.
std::string csv_number(double v);
// `v` quoted if it needs to be.
std::string csv_escape(std::string_view v);

// A CSV document built row by row; every row has the header's width.
class CsvWriter {
 public:
  explicit CsvWriter(std::vector<std::string> header);
  // Adds a row of already formatted fields (escaped here); throws std::logic_error if
  // its width differs from the header's.
  void row(const std::vector<std::string>& fields);
  const std::vector<std::string>& header() const { return header_; }
  std::size_t rows() const { return rows_; }
  const std::string& text() const { return text_; }

 private:
  void line(const std::vector<std::string>& fields);
  std::vector<std::string> header_;
  std::string text_;
  std::size_t rows_ = 0;
};

}  // namespace dmpc::study
