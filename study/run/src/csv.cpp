#include "dmpc/run/csv.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>

namespace dmpc::study {

std::string csv_number(double v) {
  if (std::isnan(v)) return "";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string csv_escape(std::string_view v) {
  if (v.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(v);
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

CsvWriter::CsvWriter(std::vector<std::string> header) : header_(std::move(header)) { line(header_); }

void CsvWriter::row(const std::vector<std::string>& fields) {
  if (fields.size() != header_.size())
    throw std::logic_error("CSV row of " + std::to_string(fields.size()) + " fields for " + std::to_string(header_.size()) + " columns");
  line(fields);
  ++rows_;
}

void CsvWriter::line(const std::vector<std::string>& fields) {
  for (std::size_t k = 0; k < fields.size(); ++k) {
    if (k) text_ += ',';
    text_ += csv_escape(fields[k]);
  }
  text_ += '\n';
}

}  // namespace dmpc::study
