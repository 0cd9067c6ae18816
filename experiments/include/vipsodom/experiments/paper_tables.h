// The VIPS-Odom paper's published numbers as data (experiments/paper/*.csv, transcribed from
// the paper's LaTeX tables), so `vipsodom table --compare-paper` can print them beside ours.
//
// Files: table_main.csv, table_ablation.csv, table_sensitivity.csv (wide: first column the
// row label "straight 0deg (#1)", one column per method/setting), table_other.csv (long:
// table,row,column,value for the association and reweighting tables, which publish only
// group means and the round trajectories) and trajectories.csv (trajectory,lot,length_m,
// our_error_m,duration_s). A value is a number or "fail".
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace vipsodom::experiments {

struct PaperValue {
  bool fail = false;
  double value = 0.0;  // meaningful when !fail
  std::string text;    // as printed in the paper ("0.13", "fail")
};

struct PaperTable {
  std::string name;                  // "main", "ablation", "sensitivity", "association", ...
  std::vector<std::string> columns;  // in file order
  std::vector<std::string> rows;     // row labels in file order
  std::map<std::pair<std::string, std::string>, PaperValue> cells;  // (row, column)

  std::optional<PaperValue> find(const std::string& row, const std::string& column) const;
  bool hasColumn(const std::string& column) const;
};

// Wide CSV (header "<label>,<col>,..."). Throws std::runtime_error "<file>:<line>: ..." for a
// wrong field count, an empty or non-numeric value (other than "fail"), or a duplicate row.
PaperTable readPaperTableCsv(const std::filesystem::path& file, const std::string& name);
// Long CSV with header "table,row,column,value"; one PaperTable per distinct `table`.
std::map<std::string, PaperTable> readPaperLongCsv(const std::filesystem::path& file);

// All tables of a directory by name: main, ablation, sensitivity, association, reweighting,
// trajectories (rows "straight 0deg (#1)", columns length_m, our_error_m, duration_s).
std::map<std::string, PaperTable> loadPaperTables(const std::filesystem::path& directory);

// Where the paper tables are: `explicit_directory` if given; else $VIPSODOM_PAPER_DIR; else
// experiments/paper relative to the running executable (build tree: <exe>/../experiments/
// paper; install: <prefix>/share/vipsodom/paper) or to the working directory. Throws listing
// the places tried.
// Fields of one CSV line split at commas (no quoting; a trailing comma gives an empty field).
std::vector<std::string> splitCsvLine(const std::string& line);

std::filesystem::path findPaperTablesDirectory(const std::string& explicit_directory = "");

// The paper's row label of a run: ("lot1", "straight_0deg") -> "straight 0deg (#1)".
// Lots other than "lot<k>" are kept as they are: ("mylot", "x") -> "x (mylot)".
std::string paperRowLabel(const std::string& lot, const std::string& trajectory);

}  // namespace vipsodom::experiments
