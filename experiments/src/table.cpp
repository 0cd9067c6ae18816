#include "vipsodom/experiments/table.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "vipsodom/datasets/trajectory_gen.h"

namespace vipsodom::experiments {

namespace {

using Kind = TableCell::Kind;

constexpr int kRowDecimals = 2;   // per-trajectory values, as in the paper
constexpr int kMeanDecimals = 3;  // group and overall means
constexpr const char* kDagger = "\u2020";
constexpr const char* kDoubleDagger = "\u2021";
constexpr const char* kWarningMark = "\u26a0";  // runs with warnings (metrics.json)
constexpr const char* kSection = "\u00a7";      // fewer seeds than the caption
constexpr const char* kApprox = "\u2248";       // not distinguishable from the best (stats)
constexpr int kPaperRankOffset = 1000;          // paper columns are ranked among themselves

// --- Layout mapping ------------------------------------------------------------------------

ColumnSpec method(const std::string& header, const std::string& folder,
                  const std::string& paper_column) {
  ColumnSpec column;
  column.header = header;
  column.folders = {folder};
  column.paper_column = paper_column;
  return column;
}

// One parameter group of the sensitivity table for one method: three settings + their std.
void addSensitivityGroup(LayoutSpec& spec, const std::string& method_folder,
                         const std::string& method_header, const std::string& paper_prefix,
                         const std::string& key, const std::string& symbol,
                         const std::vector<std::string>& values, const std::string& default_value,
                         const std::string& other_key, const std::string& other_default,
                         const std::string& fixed_text, int rank_group) {
  const std::string group = method_header + ": " + fixed_text;
  std::vector<int> settings;
  for (const std::string& value : values) {
    ColumnSpec column;
    column.header = symbol + "=" + value;
    column.group = group;
    column.folders = {methodFolderName(method_folder, {{key, value}})};
    if (value == default_value) {
      // The default setting is shared by both parameter groups; accept every way a sweep may
      // have stored it.
      column.folders.push_back(
          methodFolderName(method_folder, {{key, value}, {other_key, other_default}}));
      column.folders.push_back(methodFolderName(method_folder, {{other_key, other_default}}));
      column.folders.push_back(method_folder);
    }
    column.paper_column = paper_prefix + "_" + symbol + value;
    column.rank_group = -1;
    settings.push_back(static_cast<int>(spec.columns.size()));
    spec.columns.push_back(column);
  }
  ColumnSpec deviation;
  deviation.header = "Std.";
  deviation.group = group;
  deviation.paper_column = paper_prefix + "_" + symbol + "_std";
  deviation.std_of = settings;
  deviation.rank_group = rank_group;
  spec.columns.push_back(deviation);
}

std::map<TableLayout, LayoutSpec> makeLayoutSpecs() {
  std::map<TableLayout, LayoutSpec> specs;
  LayoutSpec main{TableLayout::kMain, "main", "main", "Localization errors", {}};
  main.columns = {method("EKF", "ekf", "EKF"), method("A-LOAM", "aloam", "A-LOAM"),
                  method("VISSLAM", "visslam", "VISSLAM"), method("VINS", "vins", "VINS"),
                  method("VIPS-Odom", "vips", "VIPS-Odom")};
  specs[main.layout] = main;

  LayoutSpec ablation{TableLayout::kAblation,
                      "ablation",
                      "ablation",
                      "Ablation: parking slots in the frontend only (+front), the backend only "
                      "(+back) or both",
                      {}};
  ablation.columns = {method("VINS", "vins", "VINS"),
                      method("Ours(+front)", "vips_front", "Ours(+front)"),
                      method("Ours(+back)", "vips_back", "Ours(+back)"),
                      method("Ours(+both)", "vips", "Ours(+both)")};
  specs[ablation.layout] = ablation;

  LayoutSpec sensitivity{TableLayout::kSensitivity,
                         "sensitivity",
                         "sensitivity",
                         "Sensitivity to the feature point number N and the keyframe number K "
                         "(Std.: sample std across the three settings)",
                         {}};
  const std::string n_key = "frontend.max_features", k_key = "backend.window_size";
  addSensitivityGroup(sensitivity, "vins", "VINS", "VINS", n_key, "N", {"50", "110", "200"}, "110",
                      k_key, "10", "feature points N (K=10)", 0);
  addSensitivityGroup(sensitivity, "vips", "Ours", "Ours", n_key, "N", {"50", "110", "200"}, "110",
                      k_key, "10", "feature points N (K=10)", 0);
  addSensitivityGroup(sensitivity, "vins", "VINS", "VINS", k_key, "K", {"7", "10", "13"}, "10",
                      n_key, "110", "keyframes K (N=110)", 1);
  addSensitivityGroup(sensitivity, "vips", "Ours", "Ours", k_key, "K", {"7", "10", "13"}, "10",
                      n_key, "110", "keyframes K (N=110)", 1);
  specs[sensitivity.layout] = sensitivity;

  LayoutSpec association{TableLayout::kAssociation,
                         "association",
                         "association",
                         "Parking-slot association: hard match (VISSLAM) vs SORT",
                         {}};
  // VISSLAM (its own back end, hard match) as a reference, not ranked: the paper's comparison
  // is hard match vs SORT with the same VIPS-Odom back end.
  ColumnSpec visslam_reference = method("VISSLAM", "visslam", "");
  visslam_reference.rank_group = -1;
  association.columns = {method("Hard match", "vips_hardmatch", "hard match"),
                         method("SORT", "vips", "SORT"), visslam_reference};
  specs[association.layout] = association;

  LayoutSpec reweighting{
      TableLayout::kReweighting, "reweighting", "reweighting", "Parking-slot reweighting", {}};
  reweighting.columns = {method("without reweighting", "vips_noreweight", "without"),
                         method("with reweighting", "vips", "with")};
  specs[reweighting.layout] = reweighting;

  // Rows are the simulator's effects (effects_table.cpp), columns these methods.
  LayoutSpec effects{TableLayout::kEffects, "effects", "", "Environment ablation", {}};
  effects.columns = {method("EKF", "ekf", ""), method("VINS", "vins", ""),
                     method("VIPS-Odom", "vips", "")};
  specs[effects.layout] = effects;
  return specs;
}

// --- Rows ----------------------------------------------------------------------------------

struct RowKey {
  std::string lot, trajectory;
  bool operator<(const RowKey& other) const {
    return std::tie(lot, trajectory) < std::tie(other.lot, other.trajectory);
  }
};

std::string groupOf(const std::string& trajectory) {
  const auto& names = datasets::maneuverNames();
  if (trajectory == "round") return "Long-distance";
  if (std::find(names.begin(), names.end(), trajectory) != names.end()) return "Short-distance";
  return "Other";
}

// Paper order: each maneuver, lot1 before lot2; unknown trajectories last, by name.
std::vector<RowKey> orderRows(const std::set<RowKey>& keys) {
  const auto& names = datasets::maneuverNames();
  auto rank = [&](const RowKey& key) {
    const auto it = std::find(names.begin(), names.end(), key.trajectory);
    return static_cast<std::size_t>(it - names.begin());
  };
  std::vector<RowKey> rows(keys.begin(), keys.end());
  std::stable_sort(rows.begin(), rows.end(), [&](const RowKey& a, const RowKey& b) {
    return std::make_tuple(rank(a), a.trajectory, a.lot) <
           std::make_tuple(rank(b), b.trajectory, b.lot);
  });
  return rows;
}

double mean(const std::vector<double>& values) {
  return std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
}

double roundTo(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

int decimalsOf(const TableRow& row) {
  return row.kind == RowKind::kTrajectory ? kRowDecimals : kMeanDecimals;
}

// Index of the runs of one sweep: folder -> row -> runs (all seeds).
using RunIndex = std::map<std::string, std::map<RowKey, std::vector<const CompletedRun*>>>;

TableCell seedMeanCell(const std::vector<const CompletedRun*>& runs) {
  TableCell cell;
  std::vector<double> values;
  for (const CompletedRun* run : runs) {
    if (!run->metrics.warnings.empty()) ++cell.seeds_with_warnings;
    if (run->metrics.status == RunStatus::kOk) {
      values.push_back(run->metrics.ate_rmse);
      cell.samples[{run->id.lot, run->id.trajectory, run->id.seed}] = run->metrics.ate_rmse;
    } else {
      ++cell.seeds_failed;
    }
  }
  cell.seeds_ok = static_cast<int>(values.size());
  if (values.empty()) {
    cell.kind = runs.empty() ? Kind::kMissing : Kind::kFail;
    return cell;
  }
  cell.kind = Kind::kValue;
  cell.value = mean(values);
  cell.seed_std = sampleStd(values);
  return cell;
}

TableCell stdAcrossCell(const std::vector<TableCell>& settings) {
  TableCell cell;
  std::vector<double> values;
  for (const TableCell& setting : settings) {
    if (setting.kind == Kind::kMissing) return cell;
    if (setting.kind == Kind::kFail) {
      cell.kind = Kind::kFail;
      return cell;
    }
    values.push_back(setting.value);
  }
  cell.kind = Kind::kValue;
  cell.value = sampleStd(values);
  return cell;
}

TableCell paperCell(const PaperTable& table, const std::string& row, const std::string& column) {
  TableCell cell;
  const auto value = table.find(row, column);
  if (!value) return cell;
  cell.kind = value->fail ? Kind::kFail : Kind::kValue;
  if (!value->fail) cell.value = value->value;
  return cell;
}

// Mean over the trajectory rows [members]; † when some member had no value.
TableCell meanCell(const std::vector<TableRow>& rows, const std::vector<std::size_t>& members,
                   std::size_t column) {
  TableCell cell;
  std::vector<double> values;
  bool any_fail = false;
  for (const std::size_t r : members) {
    const TableCell& member = rows[r].cells[column];
    if (member.kind == Kind::kValue) values.push_back(member.value);
    any_fail = any_fail || member.kind == Kind::kFail;
    cell.fewer_seeds = cell.fewer_seeds || member.fewer_seeds;
    cell.samples.insert(member.samples.begin(), member.samples.end());
  }
  if (values.empty()) {
    cell.kind = any_fail ? Kind::kFail : Kind::kMissing;
    return cell;
  }
  cell.kind = Kind::kValue;
  cell.value = mean(values);
  cell.mean_excludes_rows = values.size() < members.size();
  return cell;
}

void rankRow(TableRow& row, const std::vector<TableColumn>& columns) {
  std::map<int, std::vector<std::size_t>> groups;
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c].rank_group >= 0) groups[columns[c].rank_group].push_back(c);
  }
  const int decimals = decimalsOf(row);
  for (const auto& [unused, members] : groups) {
    if (members.size() < 2) continue;
    for (const std::size_t c : members) {
      TableCell& cell = row.cells[c];
      if (cell.kind != Kind::kValue) continue;
      const double shown = roundTo(cell.value, decimals);
      int better = 0;
      for (const std::size_t other : members) {
        const TableCell& o = row.cells[other];
        if (o.kind == Kind::kValue && roundTo(o.value, decimals) < shown) ++better;
      }
      if (better == 0) cell.rank = 1;
      if (better == 1 && members.size() >= 3) cell.rank = 2;
    }
  }
}

// Paired comparison of every ranked seed-mean column with the best of its group (see table.h):
// sets `comparison` and `indistinguishable`, and keeps bold only for a significant best.
void compareWithRowBest(TableRow& row, const std::vector<TableColumn>& columns) {
  std::map<int, std::vector<std::size_t>> groups;
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c].rank_group >= 0 && !columns[c].from_paper && !columns[c].std_across)
      groups[columns[c].rank_group].push_back(c);
  }
  for (const auto& [unused, members] : groups) {
    std::vector<std::size_t> valued;
    for (const std::size_t c : members)
      if (row.cells[c].kind == Kind::kValue) valued.push_back(c);
    if (valued.size() < 2) continue;
    // The best: bold by the printed value (rank 1); among printed ties the lower exact mean.
    std::size_t best = valued.front();
    for (const std::size_t c : valued) {
      const TableCell& cell = row.cells[c];
      const TableCell& current = row.cells[best];
      if (std::make_pair(cell.rank == 1 ? 0 : 1, cell.value) <
          std::make_pair(current.rank == 1 ? 0 : 1, current.value))
        best = c;
    }
    bool all_significant = true;
    for (const std::size_t c : valued) {
      TableCell& cell = row.cells[c];
      if (c == best) continue;
      cell.rank = 0;  // no underline with statistics
      std::vector<double> differences;
      for (const auto& [key, value] : cell.samples) {
        const auto other = row.cells[best].samples.find(key);
        if (other != row.cells[best].samples.end()) differences.push_back(value - other->second);
      }
      PairedComparison& comparison = cell.comparison;
      comparison.best_column = static_cast<int>(best);
      comparison.pairs = static_cast<int>(differences.size());
      if (!differences.empty()) {
        comparison.computed = true;
        comparison.wilcoxon = wilcoxonSignedRank(differences);
        comparison.difference = bootstrapMeanInterval(differences);
      }
      const bool significant = comparison.computed && comparison.wilcoxon.p_value < kSignificance &&
                               comparison.difference.mean > 0.0;
      cell.indistinguishable = !significant;
      all_significant = all_significant && significant;
    }
    row.cells[best].rank = all_significant ? 1 : 0;
  }
}

std::string joinSeeds(const std::set<int>& seeds) {
  if (seeds.empty()) return "none";
  std::vector<int> list(seeds.begin(), seeds.end());
  const bool contiguous = list.back() - list.front() + 1 == static_cast<int>(list.size());
  if (contiguous && list.size() > 2) {
    return std::to_string(list.front()) + "\u2013" + std::to_string(list.back());
  }
  std::string text;
  for (const int seed : list) text += (text.empty() ? "" : ", ") + std::to_string(seed);
  return text;
}

}  // namespace

// --- Public helpers ------------------------------------------------------------------------

bool SampleKey::operator<(const SampleKey& other) const {
  return std::tie(lot, trajectory, seed) < std::tie(other.lot, other.trajectory, other.seed);
}
bool SampleKey::operator==(const SampleKey& other) const {
  return std::tie(lot, trajectory, seed) == std::tie(other.lot, other.trajectory, other.seed);
}

TableLayout parseTableLayout(const std::string& name) {
  for (const TableLayout layout :
       {TableLayout::kMain, TableLayout::kAblation, TableLayout::kSensitivity,
        TableLayout::kAssociation, TableLayout::kReweighting, TableLayout::kMethods,
        TableLayout::kEffects}) {
    if (toString(layout) == name) return layout;
  }
  throw std::invalid_argument("unknown table layout '" + name +
                              "' (expected main, ablation, sensitivity, association, "
                              "reweighting, methods or effects)");
}

std::string toString(TableLayout layout) {
  switch (layout) {
    case TableLayout::kMain:
      return "main";
    case TableLayout::kAblation:
      return "ablation";
    case TableLayout::kSensitivity:
      return "sensitivity";
    case TableLayout::kAssociation:
      return "association";
    case TableLayout::kReweighting:
      return "reweighting";
    case TableLayout::kMethods:
      return "methods";
    case TableLayout::kEffects:
      return "effects";
  }
  return "?";
}

TableFormat parseTableFormat(const std::string& name) {
  if (name == "md" || name == "markdown") return TableFormat::kMarkdown;
  if (name == "latex" || name == "tex") return TableFormat::kLatex;
  if (name == "csv") return TableFormat::kCsv;
  throw std::invalid_argument("unknown table format '" + name + "' (expected md, latex or csv)");
}

const LayoutSpec& layoutSpec(TableLayout layout) {
  static const std::map<TableLayout, LayoutSpec> specs = makeLayoutSpecs();
  return specs.at(layout);
}

double sampleStd(const std::vector<double>& values) {
  if (values.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const double m = mean(values);
  double sum = 0.0;
  for (const double v : values) sum += (v - m) * (v - m);
  return std::sqrt(sum / static_cast<double>(values.size() - 1));
}

// --- Building ------------------------------------------------------------------------------

namespace {

// The `methods` layout: every method folder of the sweep is a column, ranked together.
LayoutSpec methodsLayout(const ResultsScan& scan, const std::string& sweep) {
  if (sweep.empty())
    throw std::invalid_argument("the methods layout needs the sweep to read (--sweep NAME)");
  LayoutSpec spec{TableLayout::kMethods, sweep, "", "Methods of sweep '" + sweep + "'", {}};
  std::set<std::string> folders;
  for (const CompletedRun& run : scan.runs)
    if (run.id.sweep == sweep) folders.insert(run.id.method);
  for (const std::string& folder : folders) spec.columns.push_back(method(folder, folder, ""));
  return spec;
}

}  // namespace

Table buildTable(const ResultsScan& scan, const TableOptions& options,
                 const std::map<std::string, PaperTable>* paper) {
  if (options.layout == TableLayout::kEffects) return buildEffectsTable(scan, options);
  const LayoutSpec spec = options.layout == TableLayout::kMethods
                              ? methodsLayout(scan, options.sweep)
                              : layoutSpec(options.layout);
  const std::string sweep = options.sweep.empty() ? spec.default_sweep : options.sweep;
  const PaperTable* paper_table = nullptr;
  if (options.compare_paper) {
    if (!paper || !paper->count(spec.paper_table)) {
      throw std::runtime_error("--compare-paper: the paper's '" + spec.paper_table +
                               "' table is not loaded");
    }
    paper_table = &paper->at(spec.paper_table);
  }

  RunIndex index;
  for (const CompletedRun& run : scan.runs) {
    if (run.id.sweep == sweep)
      index[run.id.method][{run.id.lot, run.id.trajectory}].push_back(&run);
  }

  // Which layout columns have runs at all; rows = every (lot, trajectory) any of them has.
  std::set<RowKey> row_keys;
  std::vector<bool> has_runs(spec.columns.size(), false);
  std::vector<std::string> all_folders;
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    for (const std::string& folder : spec.columns[c].folders) {
      all_folders.push_back(folder);
      const auto it = index.find(folder);
      if (it == index.end()) continue;
      has_runs[c] = true;
      for (const auto& [key, unused] : it->second) row_keys.insert(key);
    }
  }
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    if (spec.columns[c].std_of.empty()) continue;
    has_runs[c] = std::all_of(spec.columns[c].std_of.begin(), spec.columns[c].std_of.end(),
                              [&](int source) { return has_runs[source]; });
  }
  if (row_keys.empty()) {
    std::string folders;
    for (const std::string& folder : all_folders) folders += " " + folder;
    throw std::runtime_error("no completed runs for the " + toString(options.layout) +
                             " table in sweep '" + sweep +
                             "' (looked for method folders:" + folders + ")");
  }

  Table table;
  table.layout = options.layout;
  table.show_std = options.show_std;
  // Table columns: each kept layout column, then its paper column if comparing.
  struct Source {
    int spec_column;  // index into spec.columns
    bool paper;
  };
  std::vector<Source> sources;
  std::map<int, std::size_t> ours_position;  // spec column -> table column (ours)
  std::vector<std::string> dropped;
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    const ColumnSpec& column = spec.columns[c];
    const bool on_paper =
        paper_table && !column.paper_column.empty() && paper_table->hasColumn(column.paper_column);
    if (has_runs[c]) {
      ours_position[static_cast<int>(c)] = table.columns.size();
      table.columns.push_back(
          {column.header, column.group, false, !column.std_of.empty(), column.rank_group});
      sources.push_back({static_cast<int>(c), false});
    } else if (column.std_of.empty()) {
      dropped.push_back(column.folders.front() + " (" + column.header + ")");
    }
    if (on_paper) {
      const int rank = column.rank_group < 0 ? -1 : column.rank_group + kPaperRankOffset;
      table.columns.push_back(
          {column.header + " (paper)", column.group, true, !column.std_of.empty(), rank});
      sources.push_back({static_cast<int>(c), true});
    }
  }

  // Trajectory rows.
  std::set<std::string> alignments_seen;
  std::map<std::string, int> alignment_count;
  std::set<int> seeds;
  std::vector<std::string> failure_notes, partial_notes;
  for (const RowKey& key : orderRows(row_keys)) {
    TableRow row;
    row.kind = RowKind::kTrajectory;
    row.group = groupOf(key.trajectory);
    row.label = paperRowLabel(key.lot, key.trajectory);
    row.lot = key.lot;
    row.trajectory = key.trajectory;
    std::map<int, TableCell> ours;  // spec column -> cell
    for (std::size_t c = 0; c < spec.columns.size(); ++c) {
      const ColumnSpec& column = spec.columns[c];
      if (!column.std_of.empty()) continue;
      for (const std::string& folder : column.folders) {
        const auto by_folder = index.find(folder);
        if (by_folder == index.end()) continue;
        const auto runs = by_folder->second.find(key);
        if (runs == by_folder->second.end()) continue;
        ours[static_cast<int>(c)] = seedMeanCell(runs->second);
        const std::string where = column.header +
                                  (column.group.empty() ? "" : " [" + column.group + "]") + ", " +
                                  row.label;
        std::string reason;
        for (const CompletedRun* run : runs->second) {
          ++alignment_count[run->metrics.alignment];
          seeds.insert(run->id.seed);
          if (run->metrics.status == RunStatus::kFail && reason.empty()) {
            reason = run->metrics.failure_reason;
          }
        }
        const TableCell& cell = ours[static_cast<int>(c)];
        const std::string counts = std::to_string(cell.seeds_failed) + " of " +
                                   std::to_string(cell.seeds_failed + cell.seeds_ok) +
                                   " seeds failed";
        if (cell.kind == Kind::kFail) {
          failure_notes.push_back("fail: " + where + ": " + counts + " (" + reason + ")");
        } else if (cell.seeds_failed > 0) {
          partial_notes.push_back(std::string(kDoubleDagger) + " " + where + ": " + counts + " (" +
                                  reason + "); mean over the others");
        }
        if (cell.seeds_with_warnings > 0)
          partial_notes.push_back(std::string(kWarningMark) + " " + where + ": " +
                                  std::to_string(cell.seeds_with_warnings) +
                                  " run(s) with warnings (see their metrics.json)");
        break;
      }
    }
    for (std::size_t c = 0; c < spec.columns.size(); ++c) {
      const ColumnSpec& column = spec.columns[c];
      if (column.std_of.empty()) continue;
      std::vector<TableCell> settings;
      for (const int source : column.std_of) settings.push_back(ours[source]);
      ours[static_cast<int>(c)] = stdAcrossCell(settings);
    }
    for (const Source& source : sources) {
      row.cells.push_back(source.paper ? paperCell(*paper_table, row.label,
                                                   spec.columns[source.spec_column].paper_column)
                                       : ours[source.spec_column]);
    }
    table.rows.push_back(std::move(row));
  }

  // § cells: fewer completed seeds than the caption will state (every seed of the table).
  const int table_seeds = static_cast<int>(seeds.size());
  std::vector<std::string> fewer_notes;
  std::set<int> seeds_per_cell;
  for (TableRow& row : table.rows) {
    for (std::size_t c = 0; c < sources.size(); ++c) {
      const ColumnSpec& column = spec.columns[sources[c].spec_column];
      TableCell& cell = row.cells[c];
      if (sources[c].paper || !column.std_of.empty() || cell.kind == Kind::kMissing) continue;
      const int present = cell.seeds_ok + cell.seeds_failed;
      if (cell.kind == Kind::kValue) seeds_per_cell.insert(cell.seeds_ok);
      if (present >= table_seeds) continue;
      cell.fewer_seeds = true;
      fewer_notes.push_back(std::string(kSection) + " " + column.header +
                            (column.group.empty() ? "" : " [" + column.group + "]") + ", " +
                            row.label + ": " + std::to_string(present) + " of " +
                            std::to_string(table_seeds) + " seeds have a completed run");
    }
    for (std::size_t c = 0; c < sources.size(); ++c) {
      const ColumnSpec& column = spec.columns[sources[c].spec_column];
      if (sources[c].paper || column.std_of.empty()) continue;
      for (const int setting : column.std_of) {
        const auto position = ours_position.find(setting);
        if (position != ours_position.end() && row.cells[position->second].fewer_seeds)
          row.cells[c].fewer_seeds = true;
      }
    }
  }
  table.show_n = options.show_std && seeds_per_cell.size() > 1;

  // Swept keys that changed nothing: every setting of a Std. group gives the same ATE in every
  // run they share.
  std::vector<std::string> unchanged_notes;
  for (std::size_t c = 0; c < spec.columns.size(); ++c) {
    const ColumnSpec& column = spec.columns[c];
    if (column.std_of.empty()) continue;
    std::vector<std::size_t> positions;
    for (const int setting : column.std_of) {
      const auto position = ours_position.find(setting);
      if (position != ours_position.end()) positions.push_back(position->second);
    }
    if (positions.size() < 2 || positions.size() != column.std_of.size()) continue;
    // identical[a][b]: settings a and b agree in every run they share (and share some).
    const std::size_t k_count = positions.size();
    std::vector<std::vector<int>> shared(k_count, std::vector<int>(k_count, 0));
    std::vector<std::vector<bool>> identical(k_count, std::vector<bool>(k_count, true));
    for (const TableRow& row : table.rows) {
      if (row.kind != RowKind::kTrajectory) continue;
      for (std::size_t a = 0; a < k_count; ++a) {
        for (std::size_t b = a + 1; b < k_count; ++b) {
          const auto& first = row.cells[positions[a]].samples;
          const auto& other = row.cells[positions[b]].samples;
          for (const auto& [key, value] : first) {
            const auto it = other.find(key);
            if (it == other.end()) continue;
            ++shared[a][b];
            if (it->second != value) identical[a][b] = false;
          }
        }
      }
    }
    std::string pairs;
    bool all = true;
    int all_shared = 0;
    for (std::size_t a = 0; a < k_count; ++a) {
      for (std::size_t b = a + 1; b < k_count; ++b) {
        const bool same = identical[a][b] && shared[a][b] > 0;
        all = all && same;
        all_shared += shared[a][b];
        if (same)
          pairs += std::string(pairs.empty() ? "" : "; ") + spec.columns[column.std_of[a]].header +
                   " and " + spec.columns[column.std_of[b]].header + " in " +
                   std::to_string(shared[a][b]) + " shared runs";
      }
    }
    if (all && all_shared > 0) {
      std::string settings;
      for (const int setting : column.std_of)
        settings += (settings.empty() ? "" : ", ") + spec.columns[setting].header;
      unchanged_notes.push_back("warning: " + column.group + ": the settings " + settings +
                                " give exactly the same ATE in every shared run; the swept key "
                                "changed nothing");
    } else if (!pairs.empty()) {
      unchanged_notes.push_back("warning: " + column.group +
                                ": these settings give exactly the same ATE in every shared "
                                "run (the key did not change them): " +
                                pairs);
    }
  }

  // Group means and the overall mean.
  std::vector<TableRow> rows_with_means;
  std::vector<std::size_t> all_members;
  const auto add_mean = [&](RowKind kind, const std::string& group,
                            const std::vector<std::size_t>& members) {
    TableRow mean_row;
    mean_row.kind = kind;
    mean_row.group = group;
    mean_row.label = "Mean";
    const std::string paper_row =
        (kind == RowKind::kOverallMean ? std::string("overall") : group) + " mean";
    std::string paper_row_lower = paper_row;
    std::transform(paper_row_lower.begin(), paper_row_lower.end(), paper_row_lower.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    for (std::size_t c = 0; c < sources.size(); ++c) {
      TableCell cell = meanCell(table.rows, members, c);
      if (sources[c].paper) {
        // A published mean (association/reweighting tables) wins over one computed from rows.
        const TableCell published = paperCell(*paper_table, paper_row_lower,
                                              spec.columns[sources[c].spec_column].paper_column);
        if (published.kind != Kind::kMissing) {
          cell = published;
        } else {
          const bool complete = std::all_of(members.begin(), members.end(), [&](std::size_t r) {
            return table.rows[r].cells[c].kind != Kind::kMissing;
          });
          if (!complete) cell = TableCell{};
        }
      }
      mean_row.cells.push_back(cell);
    }
    return mean_row;
  };
  std::size_t r = 0;
  while (r < table.rows.size()) {
    const std::string group = table.rows[r].group;
    std::vector<std::size_t> members;
    for (; r < table.rows.size() && table.rows[r].group == group; ++r) {
      members.push_back(r);
      all_members.push_back(r);
    }
    for (const std::size_t m : members) rows_with_means.push_back(table.rows[m]);
    rows_with_means.push_back(add_mean(RowKind::kGroupMean, group, members));
  }
  rows_with_means.push_back(add_mean(RowKind::kOverallMean, "Overall", all_members));
  table.rows = std::move(rows_with_means);
  for (TableRow& row : table.rows) rankRow(row, table.columns);
  if (options.stats) {
    for (TableRow& row : table.rows) compareWithRowBest(row, table.columns);
  }
  // Statistics need ranked seed-mean columns; the sensitivity layout ranks only its Std.
  // columns (a spread over settings, not runs), so --stats has nothing to compare there.
  bool compared = false;
  for (const TableRow& row : table.rows) {
    for (const TableCell& cell : row.cells) compared = compared || cell.comparison.best_column >= 0;
  }
  table.show_stats = options.stats && compared;

  // Caption and notes.
  std::string alignment;
  if (alignment_count.size() == 1) {
    alignment = alignment_count.begin()->first;
  } else {
    alignment = "mixed (";
    for (const auto& [name, count] : alignment_count) {
      alignment +=
          (alignment.back() == '(' ? "" : ", ") + name + ": " + std::to_string(count) + " runs";
    }
    alignment += ")";
    table.notes.push_back("warning: the runs use different alignments " + alignment +
                          "; their errors are not comparable");
  }
  const int seed_count = static_cast<int>(seeds.size());
  std::string sweep_set;
  for (const std::string& item : options.sweep_set)
    sweep_set += (sweep_set.empty() ? "" : ", ") + item;
  bool any_fewer = false;
  for (const TableRow& row : table.rows) {
    for (const TableCell& cell : row.cells) any_fewer = any_fewer || cell.fewer_seeds;
  }
  table.caption =
      spec.what + ": ATE RMSE (m, lower is better) after " + alignment + " alignment, sweep '" +
      sweep + "'" + (sweep_set.empty() ? "" : " (every run with " + sweep_set + ")") +
      ", mean over " + std::to_string(seed_count) + (seed_count == 1 ? " seed" : " seeds") + " (" +
      joinSeeds(seeds) + ")" + (options.show_std ? " \u00b1 sample std over seeds" : "") +
      (table.show_n ? " (n: seeds in the cell)" : "") +
      (any_fewer ? std::string("; ") + kSection + ": fewer seeds than that" : "") +
      (table.show_stats ? std::string(". Bold: best and significantly better than every other "
                                      "ranked column (Wilcoxon signed-rank p < 0.05, paired over "
                                      "lot, trajectory and seed); ") +
                              kApprox + ": not distinguishable from the best."
                        : std::string(". Bold: best; underlined: second best."));
  bool any_dagger = false;
  for (const TableRow& row : table.rows) {
    for (const TableCell& cell : row.cells) any_dagger = any_dagger || cell.mean_excludes_rows;
  }
  if (any_dagger) {
    table.notes.push_back(std::string(kDagger) +
                          " mean over the rows with a value; failed (fail) and missing (\u2013) "
                          "rows are excluded.");
  }
  table.notes.insert(table.notes.end(), failure_notes.begin(), failure_notes.end());
  table.notes.insert(table.notes.end(), partial_notes.begin(), partial_notes.end());
  table.notes.insert(table.notes.end(), fewer_notes.begin(), fewer_notes.end());
  table.notes.insert(table.notes.end(), unchanged_notes.begin(), unchanged_notes.end());
  if (options.stats && !table.show_stats) {
    table.notes.push_back(
        "--stats: this layout has no ranked columns of per-run values to "
        "compare (its ranked Std. columns are spreads over settings)");
  }
  if (table.show_stats) {
    table.notes.push_back(
        "statistics: each column against its row's best on the runs both have, paired by "
        "(lot, trajectory, seed); Wilcoxon signed-rank test, two-sided (zero differences "
        "dropped; exact for up to " +
        std::to_string(kExactMaxPairs) +
        " pairs without ties, otherwise the normal approximation with tie and continuity "
        "correction); 95 % interval of the mean difference from " +
        std::to_string(kBootstrapResamples) + " bootstrap resamples (seed " +
        std::to_string(kBootstrapSeed) + ").");
  }
  if (!dropped.empty()) {
    std::string list;
    for (const std::string& name : dropped) list += (list.empty() ? "" : ", ") + name;
    table.notes.push_back("no runs in sweep '" + sweep + "' for: " + list);
  }
  if (paper_table) {
    table.notes.push_back(
        "(paper): numbers published in the VIPS-Odom paper (" + spec.paper_table +
        " table); means the paper does not print are computed from its rows; bold and "
        "underline rank our columns and the paper's columns separately.");
  }
  return table;
}

// --- Rendering -----------------------------------------------------------------------------

namespace {

enum class Markup { kMarkdown, kLatex, kPlain };

std::string fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

std::string cellText(const TableCell& cell, const TableColumn& column, const TableRow& row,
                     bool show_std, bool show_n, Markup markup) {
  if (cell.kind == Kind::kFail) return "fail";
  if (cell.kind == Kind::kMissing) return markup == Markup::kLatex ? "--" : "\u2013";
  const int decimals = decimalsOf(row);
  std::string text = fixed(cell.value, decimals);
  if (show_std && !column.std_across && std::isfinite(cell.seed_std)) {
    text += markup == Markup::kLatex ? " $\\pm$ " : " \u00b1 ";
    text += fixed(cell.seed_std, decimals);
  }
  if (cell.rank == 1) {
    text = markup == Markup::kLatex ? "\\textbf{" + text + "}" : "**" + text + "**";
  } else if (cell.rank == 2) {
    text = markup == Markup::kLatex ? "\\underline{" + text + "}" : "<u>" + text + "</u>";
  }
  const bool partial = cell.seeds_failed > 0;
  if (markup == Markup::kLatex) {
    if (cell.mean_excludes_rows) text += "\\textsuperscript{\\dag}";
    if (partial) text += "\\textsuperscript{\\ddag}";
    if (cell.fewer_seeds) text += "\\textsuperscript{\\S}";
    if (cell.indistinguishable) text += "$^{\\approx}$";
    if (cell.seeds_with_warnings > 0) text += "\\textsuperscript{w}";
  } else {
    if (cell.mean_excludes_rows) text += kDagger;
    if (partial) text += kDoubleDagger;
    if (cell.fewer_seeds) text += kSection;
    if (cell.indistinguishable) text += kApprox;
    if (cell.seeds_with_warnings > 0) text += kWarningMark;
  }
  if (show_n && row.kind == RowKind::kTrajectory && !column.std_across && !column.from_paper)
    text += " (n=" + std::to_string(cell.seeds_ok) + ")";
  return text;
}

std::string groupLabel(const TableRow& row, bool first_of_group) {
  if (row.kind == RowKind::kOverallMean) return "Overall";
  return first_of_group ? row.group : "";
}

std::string latexEscape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '#':
      case '_':
      case '%':
      case '&':
      case '$':
      case '{':
      case '}':
        out += '\\';
        out += c;
        break;
      case '~':
        out += "\\textasciitilde{}";
        break;
      case '\\':
        out += "\\textbackslash{}";
        break;
      case '^':
        out += "\\textasciicircum{}";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Escapes and writes "45deg" as 45$^\circ$, "±" and the note markers in LaTeX.
std::string latexText(const std::string& text) {
  std::string out = latexEscape(text);
  out = std::regex_replace(out, std::regex("([0-9]+)deg"), "$1$^\\circ$");
  const std::pair<const char*, const char*> symbols[] = {{"\u2020", "\\textsuperscript{\\dag}"},
                                                         {"\u2021", "\\textsuperscript{\\ddag}"},
                                                         {"\u00a7", "\\textsuperscript{\\S}"},
                                                         {"\u2248", "$\\approx$"},
                                                         {"\u00b1", "$\\pm$"},
                                                         {"\u2013", "--"}};
  for (const auto& [from, to] : symbols) {
    std::size_t at = 0;
    while ((at = out.find(from, at)) != std::string::npos) {
      out.replace(at, std::string(from).size(), to);
      at += std::string(to).size();
    }
  }
  return out;
}

std::string markdownHeader(const TableColumn& column) {
  return column.group.empty() ? column.header : column.group + " " + column.header;
}

std::string scientific(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), value < 1e-3 ? "%.1e" : "%.3f", value);
  return buffer;
}

// One line of the statistics listing: the fields of a computed comparison, as text.
struct StatsLine {
  std::string row, column, best, pairs, mean, interval, p, test;
};

std::vector<StatsLine> statsLines(const Table& table) {
  std::vector<StatsLine> lines;
  for (const TableRow& row : table.rows) {
    const std::string label = row.kind == RowKind::kTrajectory ? row.label : row.group + " mean";
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      const PairedComparison& comparison = row.cells[c].comparison;
      if (comparison.best_column < 0) continue;
      StatsLine line;
      line.row = label;
      line.column = markdownHeader(table.columns[c]);
      line.best = markdownHeader(table.columns[comparison.best_column]);
      line.pairs = std::to_string(comparison.pairs);
      if (comparison.computed) {
        line.mean = fixed(comparison.difference.mean, 4);
        line.interval = "[" + fixed(comparison.difference.low, 4) + ", " +
                        fixed(comparison.difference.high, 4) + "]";
        line.p = scientific(comparison.wilcoxon.p_value);
        line.test = comparison.wilcoxon.exact ? "exact" : "normal";
      }
      lines.push_back(line);
    }
  }
  return lines;
}

}  // namespace

std::string renderMarkdown(const Table& table) {
  std::ostringstream out;
  out << "Table: " << table.caption << "\n\n| Group | Trajectory |";
  for (const TableColumn& column : table.columns) out << " " << markdownHeader(column) << " |";
  out << "\n|---|---|";
  for (std::size_t c = 0; c < table.columns.size(); ++c) out << "---:|";
  out << "\n";
  std::string previous_group;
  for (const TableRow& row : table.rows) {
    const bool first = row.group != previous_group;
    previous_group = row.group;
    const std::string label = row.kind == RowKind::kTrajectory ? row.label : "*Mean*";
    out << "| " << groupLabel(row, first) << " | " << label << " |";
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      out << " "
          << cellText(row.cells[c], table.columns[c], row, table.show_std, table.show_n,
                      Markup::kMarkdown)
          << " |";
    }
    out << "\n";
  }
  if (!table.notes.empty()) {
    out << "\n";
    for (const std::string& note : table.notes) out << "- " << note << "\n";
  }
  if (table.show_stats) {
    out << "\nPaired statistics (difference = column \u2212 best, metres):\n\n"
        << "| Row | Column | Best | pairs | mean diff | 95 % CI | p | test |\n"
        << "|---|---|---|---:|---:|---:|---:|---|\n";
    for (const StatsLine& l : statsLines(table)) {
      out << "| " << l.row << " | " << l.column << " | " << l.best << " | " << l.pairs << " | "
          << (l.mean.empty() ? "\u2013" : l.mean) << " | "
          << (l.interval.empty() ? "\u2013" : l.interval) << " | " << (l.p.empty() ? "\u2013" : l.p)
          << " | " << l.test << " |\n";
    }
  }
  return out.str();
}

std::string renderLatex(const Table& table) {
  const std::size_t width = table.columns.size() + 2;
  const bool wide = table.columns.size() > 6;
  const std::string environment = wide ? "table*" : "table";
  std::ostringstream out;
  out << "% requires \\usepackage{booktabs}\n"
      << "\\begin{" << environment << "}[t]\n\\centering\n"
      << "\\caption{" << latexText(table.caption) << "}\n"
      << "\\label{tab:" << toString(table.layout) << "}\n"
      << "\\begin{tabular}{ll" << std::string(table.columns.size(), 'c') << "}\n\\toprule\n";
  // Spanning group headers (sensitivity) with a cmidrule under each span.
  const bool grouped = std::any_of(table.columns.begin(), table.columns.end(),
                                   [](const TableColumn& c) { return !c.group.empty(); });
  if (grouped) {
    std::ostringstream rules;
    out << " & ";
    for (std::size_t c = 0; c < table.columns.size();) {
      std::size_t end = c;
      while (end < table.columns.size() && table.columns[end].group == table.columns[c].group)
        ++end;
      out << " & \\multicolumn{" << end - c << "}{c}{" << latexText(table.columns[c].group) << "}";
      if (!table.columns[c].group.empty()) {
        rules << "\\cmidrule(lr){" << c + 3 << "-" << end + 2 << "}";
      }
      c = end;
    }
    out << " \\\\\n" << rules.str() << "\n";
  }
  out << "Group & Trajectory";
  for (const TableColumn& column : table.columns) out << " & " << latexText(column.header);
  out << " \\\\\n\\midrule\n";
  std::string previous_group;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const TableRow& row = table.rows[r];
    const bool first = row.group != previous_group;
    previous_group = row.group;
    if (row.kind == RowKind::kGroupMean) out << "\\cmidrule(l){2-" << width << "}\n";
    if (row.kind == RowKind::kOverallMean) out << "\\midrule\n";
    const std::string label = row.kind == RowKind::kTrajectory ? row.label : "Mean";
    out << latexText(groupLabel(row, first)) << " & " << latexText(label);
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      out << " & "
          << cellText(row.cells[c], table.columns[c], row, table.show_std, table.show_n,
                      Markup::kLatex);
    }
    out << " \\\\\n";
    if (row.kind == RowKind::kGroupMean && r + 1 < table.rows.size() &&
        table.rows[r + 1].kind != RowKind::kOverallMean) {
      out << "\\midrule\n";
    }
  }
  out << "\\bottomrule\n\\end{tabular}\n";
  if (!table.notes.empty()) {
    out << "\n\\smallskip\n{\\footnotesize\n";
    for (const std::string& note : table.notes) out << latexText(note) << "\\\\\n";
    out << "}\n";
  }
  out << "\\end{" << environment << "}\n";
  if (table.show_stats) {
    out << "\n\\begin{table}[t]\n\\centering\n\\caption{Paired statistics of table "
           "\\ref{tab:"
        << toString(table.layout)
        << "}: each column against its row's best (difference = column $-$ best, m).}\n"
           "\\begin{tabular}{lllrrrrl}\n\\toprule\nRow & Column & Best & pairs & mean diff & "
           "95\\,\\% CI & $p$ & test \\\\\n\\midrule\n";
    for (const StatsLine& l : statsLines(table)) {
      out << latexText(l.row) << " & " << latexText(l.column) << " & " << latexText(l.best) << " & "
          << l.pairs << " & " << (l.mean.empty() ? "--" : l.mean) << " & "
          << (l.interval.empty() ? "--" : l.interval) << " & " << (l.p.empty() ? "--" : l.p)
          << " & " << l.test << " \\\\\n";
    }
    out << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
  }
  return out.str();
}

std::string renderCsv(const Table& table) {
  std::ostringstream out;
  auto quote = [](const std::string& text) {
    if (text.find_first_of(",\"\n") == std::string::npos) return text;
    std::string quoted = "\"";
    for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
  };
  out << "group,trajectory";
  for (const TableColumn& column : table.columns) {
    out << "," << quote(markdownHeader(column));
    if (table.show_std && !column.std_across && !column.from_paper) {
      out << "," << quote(markdownHeader(column) + " std");
    }
    if (table.show_stats && !column.std_across && !column.from_paper) {
      for (const char* field : {" p", " diff", " diff_ci_low", " diff_ci_high"})
        out << "," << quote(markdownHeader(column) + field);
    }
  }
  out << "\n";
  for (const TableRow& row : table.rows) {
    out << quote(row.group) << "," << quote(row.kind == RowKind::kTrajectory ? row.label : "mean");
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      const TableCell& cell = row.cells[c];
      const TableColumn& column = table.columns[c];
      out << ",";
      if (cell.kind == Kind::kFail) out << "fail";
      if (cell.kind == Kind::kValue) out << fixed(cell.value, 4);
      if (table.show_std && !column.std_across && !column.from_paper) {
        out << ",";
        if (cell.kind == Kind::kValue && std::isfinite(cell.seed_std))
          out << fixed(cell.seed_std, 4);
      }
      if (table.show_stats && !column.std_across && !column.from_paper) {
        const PairedComparison& comparison = cell.comparison;
        if (comparison.computed) {
          char fields[160];
          std::snprintf(fields, sizeof(fields), ",%.4g,%.4f,%.4f,%.4f", comparison.wilcoxon.p_value,
                        comparison.difference.mean, comparison.difference.low,
                        comparison.difference.high);
          out << fields;
        } else {
          out << ",,,,";
        }
      }
    }
    out << "\n";
  }
  return out.str();
}

std::string renderTable(const Table& table, TableFormat format) {
  switch (format) {
    case TableFormat::kMarkdown:
      return renderMarkdown(table);
    case TableFormat::kLatex:
      return renderLatex(table);
    case TableFormat::kCsv:
      return renderCsv(table);
  }
  return "";
}

}  // namespace vipsodom::experiments
