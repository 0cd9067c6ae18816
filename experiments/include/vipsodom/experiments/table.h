// RMSE tables in the paper's layouts, from a results tree (results_tree.h).
//
// Rows: one per (lot, trajectory) in the paper's order — each maneuver with lot1 "(#1)" then
// lot2 "(#2)" — grouped into Short-distance (the seven parking maneuvers), Long-distance
// (round) and Other (any trajectory the paper does not have), each group followed by its mean,
// then the overall mean over all trajectory rows. Only rows with at least one run appear.
//
// Cells: the ATE RMSE (metrics.json "ate_rmse", metres) averaged over the seeds of the run,
// optionally ± the sample standard deviation over seeds (n-1; shown when ≥ 2 seeds succeeded).
// A run whose seeds all failed shows "fail"; if only some seeds failed the mean is over the
// successful ones and marked ‡. Means (group and overall) average the rows that have a value;
// rows that failed or have no run are left out and the mean is marked †. Per-trajectory cells
// have 2 decimals, means 3, as in the paper. In each row the best value (compared as printed)
// is bold and the second underlined — ties share the rank, and "second" means one better value
// exists (competition ranking, as the paper marks ties); the second is marked only when at
// least three columns compete.
//
// Column mapping (layoutSpec; the first method folder with runs for a row feeds the cell):
//   main        sweep main:        ekf | aloam | visslam | vins | vips
//   ablation    sweep ablation:    vins | vips_front | vips_back | vips
//   sensitivity sweep sensitivity: for vins and vips: frontend.max_features N ∈ {50,110,200}
//               at K = 10, and backend.window_size K ∈ {7,10,13} at N = 110, each with the
//               sample std across its three settings ("Std.", the ranked columns). Folders
//               <method>@frontend.max_features=<N> and <method>@backend.window_size=<K>; the
//               shared default setting (N = 110, K = 10) may also be stored as the plain
//               <method> folder or with both keys.
//   association sweep association: vips_hardmatch (hard match) | vips (SORT) | visslam
//               (reference, not ranked)
//   reweighting sweep reweighting: vips_noreweight (without) | vips (with)
//   effects     sweep effects: rows are worlds, not trajectories (buildEffectsTable)
// Columns without any run are dropped (and named in a note); with compare-paper the paper's
// number for the same row and method follows each column ("(paper)"), kept even when ours has
// no runs; paper means not published are computed the same way from its per-row numbers.
//
// Caption: what is measured, the sweep, the seeds and the alignment read from the runs'
// metrics (a mix of alignments is stated as such and noted), and the sweep's own overrides
// (`set:` of the sweep file, TableOptions::sweep_set) when it has any.
//
// Honest cells. The caption's seed count is every seed any run of the table has. A cell with
// fewer completed seeds than that (a seed whose metrics.json is missing) is marked § and
// named in a note; a mean over rows with such a cell carries § too. With show_std, every
// trajectory cell also shows its n when n varies across the table. Markers: † a mean that left
// out failed or missing rows; ‡ some seeds of the cell failed, the mean is over the others.
//
// Statistics (TableOptions::stats, paired_stats.h). For every row and every ranked group of
// seed-mean columns, the best column (lowest value) is compared with each other column on the
// runs they share, paired by (lot, trajectory, seed): the Wilcoxon signed-rank p-value of the
// differences and the bootstrap 95 % interval of their mean. Bold then means "best and
// significantly better (p < kSignificance) than every other column of the group"; ≈ marks a
// column not distinguishable from the best (p ≥ kSignificance, or no shared runs); nothing is
// underlined. Trajectory rows pair over the seeds (3 seeds can never reach p < 0.05: the
// smallest exact two-sided p of n = 3 is 0.25), mean rows over every run of their rows.
//
// Swept keys that change nothing: in the sensitivity layout, when every setting of a parameter
// group gives exactly the same ATE in every shared run, a warning note says that the key did
// not change the results.
#pragma once

#include <limits>
#include <map>
#include <string>
#include <vector>

#include "vipsodom/experiments/paired_stats.h"
#include "vipsodom/experiments/paper_tables.h"
#include "vipsodom/experiments/results_tree.h"

namespace vipsodom::experiments {

// kMethods: one column per method folder of the sweep (by name), for sweeps of methods the
// paper has no table for (e.g. a new window module); needs TableOptions::sweep.
// kEffects: the environment ablation (sweep `effects`): each method in the clean world and with
// each real-world error source alone.
enum class TableLayout {
  kMain,
  kAblation,
  kSensitivity,
  kAssociation,
  kReweighting,
  kMethods,
  kEffects
};
// "main" | "ablation" | "sensitivity" | "association" | "reweighting" | "methods" | "effects";
// throws listing them.
TableLayout parseTableLayout(const std::string& name);
std::string toString(TableLayout layout);

enum class TableFormat { kMarkdown, kLatex, kCsv };
// "md" | "latex" | "csv"; throws listing them.
TableFormat parseTableFormat(const std::string& name);

struct ColumnSpec {
  std::string header;                // "VINS", "N=50", "Std."
  std::string group;                 // spanning header ("VINS: feature points N (K = 10)")
  std::vector<std::string> folders;  // method folders, in order of preference
  std::string paper_column;          // column of the paper's table, "" for none
  std::vector<int> std_of;           // non-empty: sample std across these columns (indices)
  int rank_group = 0;                // columns ranked together; -1 = not ranked
};

struct LayoutSpec {
  TableLayout layout = TableLayout::kMain;
  std::string default_sweep;
  std::string paper_table;  // name in loadPaperTables()
  std::string what;         // first words of the caption
  std::vector<ColumnSpec> columns;
};
// The fixed layouts (not kMethods, whose columns come from the results).
const LayoutSpec& layoutSpec(TableLayout layout);

inline constexpr double kSignificance = 0.05;

struct TableOptions {
  TableLayout layout = TableLayout::kMain;
  std::string sweep;  // empty: the layout's default sweep
  bool show_std = false;
  bool compare_paper = false;
  bool stats = false;  // paired statistics against each row's best (see above)
  // The sweep's own overrides (`set:` of its file, "key=value"), shown in the caption.
  std::vector<std::string> sweep_set;
};

// One run of a cell: (lot, trajectory, seed).
struct SampleKey {
  std::string lot, trajectory;
  int seed = 0;
  bool operator<(const SampleKey& other) const;
  bool operator==(const SampleKey& other) const;
};

// A non-best column against the best of its row and rank group.
struct PairedComparison {
  bool computed = false;
  int best_column = -1;  // table column it is compared with
  int pairs = 0;         // shared ok runs
  WilcoxonResult wilcoxon;
  BootstrapInterval difference;  // of (this − best), metres
};

struct TableCell {
  enum class Kind { kValue, kFail, kMissing };
  Kind kind = Kind::kMissing;
  double value = std::numeric_limits<double>::quiet_NaN();
  double seed_std = std::numeric_limits<double>::quiet_NaN();  // NaN unless ≥ 2 seeds ok
  int seeds_ok = 0;
  int seeds_failed = 0;
  int seeds_with_warnings = 0;          // ⚠: runs whose metrics.json lists warnings
  bool mean_excludes_rows = false;      // †: a mean that left out failed/missing rows
  bool fewer_seeds = false;             // §: fewer completed seeds than the caption says
  int rank = 0;                         // 1 = bold, 2 = underlined, 0 = plain
  bool indistinguishable = false;       // ≈ (stats): not distinguishable from the row's best
  std::map<SampleKey, double> samples;  // ATE of every ok run behind the cell
  PairedComparison comparison;          // stats only, for a non-best column
};

struct TableColumn {
  std::string header;
  std::string group;
  bool from_paper = false;
  bool std_across = false;
  int rank_group = -1;
};

enum class RowKind { kTrajectory, kGroupMean, kOverallMean };
struct TableRow {
  RowKind kind = RowKind::kTrajectory;
  std::string group;            // "Short-distance", "Long-distance", "Other", "Overall"
  std::string label;            // "straight 0deg (#1)" or "Mean"
  std::string lot, trajectory;  // trajectory rows only
  std::vector<TableCell> cells;
};

struct Table {
  TableLayout layout = TableLayout::kMain;
  std::string caption;
  std::vector<TableColumn> columns;
  std::vector<TableRow> rows;
  std::vector<std::string> notes;  // footnotes, plain text (markers † ‡ § ≈ as UTF-8)
  bool show_std = false;
  bool show_n = false;  // show_std and the number of seeds differs between cells
  bool show_stats = false;
};

// Builds the table of `options.layout` from the completed runs of the scan. `paper` (from
// loadPaperTables) is required when options.compare_paper. Throws std::runtime_error when
// the sweep has no run for any column of the layout (naming the sweep and the folders).
Table buildTable(const ResultsScan& scan, const TableOptions& options,
                 const std::map<std::string, PaperTable>* paper = nullptr);

// The `effects` layout (sweep effects, experiments/configs/sweeps/effects.yaml): which
// real-world error hurts which method, by how much. One row per world — "clean" (the plain
// method folders) and each effect (folders <method>@effect=<name>) — and per method (ekf,
// vins, vips) two columns: the ATE RMSE averaged over every successful run of the row
// (lot × trajectory × seed; ‡ when some failed) and "Δ %", the mean paired difference to the
// clean run of the same (lot, trajectory, seed) relative to the clean mean of those pairs.
Table buildEffectsTable(const ResultsScan& scan, const TableOptions& options);

std::string renderTable(const Table& table, TableFormat format);
std::string renderMarkdown(const Table& table);
std::string renderLatex(const Table& table);  // booktabs; needs \usepackage{booktabs}
std::string renderCsv(const Table& table);    // plain values, no markup or notes

// Sample standard deviation (n-1); NaN for fewer than two values.
double sampleStd(const std::vector<double>& values);

}  // namespace vipsodom::experiments
