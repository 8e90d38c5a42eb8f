// CSV fields the way RFC 4180 writes them, for the text fields of afbench's CSV files (a method
// or a label a user chose): a field holding a comma, a double quote or a line break is enclosed
// in double quotes, its quotes doubled; any other field is written as it is.
#pragma once

#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

namespace afb {

inline std::string CsvField(std::string_view s) {
  if (s.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(s);
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

// The fields of one CSV row (a line without its line break), quoted fields unquoted: the
// inverse of CsvField over fields joined by commas. False when a quoted field is not closed,
// or its closing quote is followed by something other than a comma or the row's end.
inline bool SplitCsvRow(std::string_view row, std::vector<std::string>* fields) {
  fields->clear();
  size_t i = 0;
  while (true) {
    std::string field;
    if (i < row.size() && row[i] == '"') {
      for (++i;; ++i) {
        if (i >= row.size()) return false;  // not closed
        if (row[i] != '"') {
          field += row[i];
        } else if (i + 1 < row.size() && row[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          break;
        }
      }
      ++i;  // past the closing quote
      if (i < row.size() && row[i] != ',') return false;
    } else {
      const size_t end = std::min(row.find(',', i), row.size());
      field = std::string(row.substr(i, end - i));
      i = end;
    }
    fields->push_back(std::move(field));
    if (i >= row.size()) return true;
    ++i;  // past the comma: a field follows, empty when the row ends here
  }
}

}  // namespace afb
