// robocut-eval's report: the paper's table (paper-spec.md) the results are set beside, the human
// results file, and results.md written from the evaluation's JSON (docs/results.md).
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace robocut::apps {

/// R, CE, CR for RL / FP / human, mean and std, as the paper reports them (NaN: not given).
struct PaperRow {
  const char* food;
  const char* knife;
  double r[3], r_sd[3], ce[3], ce_sd[3], cr[3], cr_sd[3];
};
/// The paper's row of `food`, nullptr for a food the paper did not cut.
const PaperRow* paper_row(const std::string& food);

/// The paper's ten foods, in its table's order.
std::vector<std::string> paper_foods();

/// A finite number as JSON, anything else as null.
nlohmann::json num(double v);

/// The human-evaluation results (`robocut-human-results/1`, docs/results.md), null for "".
/// Throws IoError (unreadable) or FormatError naming the key that is wrong.
nlohmann::json load_human(const std::string& path);

/// results.md from the evaluation's JSON (what `robocut-eval paper` writes beside it).
std::string results_md(const nlohmann::json& all);

}  // namespace robocut::apps
