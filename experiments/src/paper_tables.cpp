#include "vipsodom/experiments/paper_tables.h"
#include "vipsodom/experiments/shipped_files.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace vipsodom::experiments {
namespace fs = std::filesystem;

namespace {

// Non-empty lines with their 1-based numbers; '\r' stripped so Windows line ends read too.
std::vector<std::pair<int, std::string>> readLines(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot open paper table");
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty()) lines.emplace_back(number, line);
  }
  if (lines.empty()) throw std::runtime_error(file.string() + ": empty paper table");
  return lines;
}

PaperValue parseValue(const std::string& text, const fs::path& file, int line) {
  PaperValue value;
  value.text = text;
  if (text == "fail") {
    value.fail = true;
    return value;
  }
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value.value);
  if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size()) {
    throw std::runtime_error(file.string() + ":" + std::to_string(line) +
                             ": expected a number or 'fail', got '" + text + "'");
  }
  return value;
}

void addCell(PaperTable& table, const std::string& row, const std::string& column, PaperValue value,
             const fs::path& file, int line) {
  if (std::find(table.rows.begin(), table.rows.end(), row) == table.rows.end()) {
    table.rows.push_back(row);
  }
  if (!table.hasColumn(column)) table.columns.push_back(column);
  if (!table.cells.emplace(std::make_pair(row, column), std::move(value)).second) {
    throw std::runtime_error(file.string() + ":" + std::to_string(line) + ": duplicate cell (" +
                             row + ", " + column + ")");
  }
}

}  // namespace

std::optional<PaperValue> PaperTable::find(const std::string& row,
                                           const std::string& column) const {
  const auto it = cells.find({row, column});
  if (it == cells.end()) return std::nullopt;
  return it->second;
}

bool PaperTable::hasColumn(const std::string& column) const {
  return std::find(columns.begin(), columns.end(), column) != columns.end();
}

PaperTable readPaperTableCsv(const fs::path& file, const std::string& name) {
  const auto lines = readLines(file);
  const std::vector<std::string> header = splitCsvLine(lines.front().second);
  if (header.size() < 2) {
    throw std::runtime_error(file.string() + ":" + std::to_string(lines.front().first) +
                             ": expected a header with a label column and value columns");
  }
  PaperTable table;
  table.name = name;
  table.columns.assign(header.begin() + 1, header.end());
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto& [number, line] = lines[i];
    const std::vector<std::string> fields = splitCsvLine(line);
    if (fields.size() != header.size()) {
      throw std::runtime_error(file.string() + ":" + std::to_string(number) + ": expected " +
                               std::to_string(header.size()) + " fields, got " +
                               std::to_string(fields.size()));
    }
    for (std::size_t c = 1; c < fields.size(); ++c) {
      addCell(table, fields[0], header[c], parseValue(fields[c], file, number), file, number);
    }
  }
  return table;
}

std::map<std::string, PaperTable> readPaperLongCsv(const fs::path& file) {
  const auto lines = readLines(file);
  if (lines.front().second != "table,row,column,value") {
    throw std::runtime_error(file.string() + ":" + std::to_string(lines.front().first) +
                             ": expected the header 'table,row,column,value'");
  }
  std::map<std::string, PaperTable> tables;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto& [number, line] = lines[i];
    const std::vector<std::string> fields = splitCsvLine(line);
    if (fields.size() != 4) {
      throw std::runtime_error(file.string() + ":" + std::to_string(number) +
                               ": expected 4 fields (table,row,column,value), got " +
                               std::to_string(fields.size()));
    }
    PaperTable& table = tables[fields[0]];
    table.name = fields[0];
    addCell(table, fields[1], fields[2], parseValue(fields[3], file, number), file, number);
  }
  return tables;
}

std::map<std::string, PaperTable> loadPaperTables(const fs::path& directory) {
  std::map<std::string, PaperTable> tables;
  for (const char* name : {"main", "ablation", "sensitivity"}) {
    tables[name] = readPaperTableCsv(directory / ("table_" + std::string(name) + ".csv"), name);
  }
  for (auto& [name, table] : readPaperLongCsv(directory / "table_other.csv")) {
    tables[name] = std::move(table);
  }
  // trajectories.csv keys rows by (trajectory, lot): re-keyed to the common row label.
  const fs::path file = directory / "trajectories.csv";
  PaperTable& trajectories = tables["trajectories"];
  trajectories.name = "trajectories";
  const auto lines = readLines(file);
  const std::vector<std::string> header = splitCsvLine(lines.front().second);
  if (header.size() < 3 || header[0] != "trajectory" || header[1] != "lot") {
    throw std::runtime_error(file.string() + ":" + std::to_string(lines.front().first) +
                             ": expected the header 'trajectory,lot,...'");
  }
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto& [number, line] = lines[i];
    const std::vector<std::string> fields = splitCsvLine(line);
    if (fields.size() != header.size()) {
      throw std::runtime_error(file.string() + ":" + std::to_string(number) + ": expected " +
                               std::to_string(header.size()) + " fields, got " +
                               std::to_string(fields.size()));
    }
    const std::string row = fields[0] + " (#" + fields[1] + ")";
    for (std::size_t c = 2; c < fields.size(); ++c) {
      addCell(trajectories, row, header[c], parseValue(fields[c], file, number), file, number);
    }
  }
  return tables;
}

std::vector<std::string> splitCsvLine(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  std::string field;
  while (std::getline(stream, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

fs::path findPaperTablesDirectory(const std::string& explicit_directory) {
  return findShippedDirectory("paper", "table_main.csv", "VIPSODOM_PAPER_DIR", explicit_directory,
                              "paper tables (table_main.csv)",
                              "(use --paper-dir or set VIPSODOM_PAPER_DIR)");
}

std::string paperRowLabel(const std::string& lot, const std::string& trajectory) {
  std::string name = trajectory;
  std::replace(name.begin(), name.end(), '_', ' ');
  if (lot.size() > 3 && lot.compare(0, 3, "lot") == 0 &&
      std::all_of(lot.begin() + 3, lot.end(), [](char c) { return std::isdigit(c); })) {
    return name + " (#" + lot.substr(3) + ")";
  }
  return name + " (" + lot + ")";
}

}  // namespace vipsodom::experiments
