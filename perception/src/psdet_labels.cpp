#include "vipsodom/perception/psdet_labels.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace vipsodom::perception {
namespace {

// The text between <tag> and </tag> starting the search at `from`; npos when absent.
bool elementText(const std::string& xml, const std::string& tag, size_t from, std::string& text,
                 size_t& end) {
  const std::string open = "<" + tag + ">", close = "</" + tag + ">";
  const size_t begin = xml.find(open, from);
  if (begin == std::string::npos) return false;
  const size_t stop = xml.find(close, begin);
  if (stop == std::string::npos) return false;
  text = xml.substr(begin + open.size(), stop - begin - open.size());
  end = stop + close.size();
  return true;
}

double number(const std::string& text, const std::string& path, const std::string& what) {
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (text.find_first_not_of(" \t\r\n", used) == std::string::npos) return v;
  } catch (const std::exception&) {
  }
  throw std::runtime_error(path + ": " + what + ": expected a number, got '" + text + "'");
}

}  // namespace

SlotGroundTruth readPsdetLabels(const std::string& xml_path, int image_cols, int image_rows) {
  std::ifstream in(xml_path);
  if (!in) throw std::runtime_error(xml_path + ": cannot read PSDet label file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string xml = buffer.str();
  std::string size_xml, rows_text, cols_text;
  size_t end = 0, ignored = 0;
  if (!elementText(xml, "imagesize", 0, size_xml, end) ||
      !elementText(size_xml, "nrows", 0, rows_text, ignored) ||
      !elementText(size_xml, "ncols", 0, cols_text, ignored))
    throw std::runtime_error(xml_path + ": no <imagesize> with <nrows> and <ncols>");
  const double label_rows = number(rows_text, xml_path, "nrows");
  const double label_cols = number(cols_text, xml_path, "ncols");
  if (!(label_rows > 0 && label_cols > 0))
    throw std::runtime_error(xml_path + ": <imagesize> must be positive");
  const double sx = image_cols / label_cols, sy = image_rows / label_rows;
  SlotGroundTruth truth;
  std::string pt, x_text, y_text;
  for (size_t from = 0; elementText(xml, "pt", from, pt, from);) {
    if (!elementText(pt, "x", 0, x_text, ignored) || !elementText(pt, "y", 0, y_text, ignored))
      throw std::runtime_error(xml_path + ": <pt> without <x> and <y>");
    const double x = number(x_text, xml_path, "pt x"), y = number(y_text, xml_path, "pt y");
    truth.marking_points_px.emplace_back((x + 0.5) * sx - 0.5, (y + 0.5) * sy - 0.5);
  }
  return truth;
}

}  // namespace vipsodom::perception
