#include "robocut/knife/classifier.hpp"

#include <svm.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>

#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/random.hpp"

namespace robocut::knife {
namespace {

constexpr const char* kMagic = "robocut-knife-model";

void quiet(const char*) {}
struct QuietLibsvm {
  QuietLibsvm() { svm_set_print_string_function(&quiet); }  // process-global: set once
};

std::string fmt(double v) {
  char buf[40];
  auto r = std::to_chars(buf, buf + sizeof buf, v);  // locale-independent, round-trips
  return std::string(buf, r.ptr);
}

struct Scaled {
  std::vector<double> lo, hi;
  void fit(const std::vector<Sample>& s) {
    const std::size_t n = s.front().x.size();
    lo.assign(n, 1e300);
    hi.assign(n, -1e300);
    for (const auto& x : s) {
      for (std::size_t i = 0; i < n; ++i) {
        lo[i] = std::min(lo[i], x.x[i]);
        hi[i] = std::max(hi[i], x.x[i]);
      }
    }
  }
};

inline double scale1(double v, double lo, double hi) noexcept {
  // svm-scale's mapping to [-1, 1]; a constant feature maps to 0. Not clipped (as svm-scale).
  return hi > lo ? -1.0 + 2.0 * (v - lo) / (hi - lo) : 0.0;
}

/// A libsvm problem built from samples, scaled; owns the node storage.
struct Problem {
  std::vector<double> y;
  std::vector<svm_node> nodes;
  std::vector<svm_node*> rows;
  svm_problem prob{};
  Problem(const std::vector<Sample>& s, const std::vector<std::size_t>& idx, const Scaled& sc) {
    const std::size_t n = sc.lo.size();
    nodes.resize(idx.size() * (n + 1));
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const Sample& smp = s[idx[k]];
      y.push_back(smp.y);
      for (std::size_t i = 0; i < n; ++i) {
        nodes[k * (n + 1) + i] = {static_cast<int>(i + 1), scale1(smp.x[i], sc.lo[i], sc.hi[i])};
      }
      nodes[k * (n + 1) + n] = {-1, 0.0};
    }
    for (std::size_t k = 0; k < idx.size(); ++k) rows.push_back(&nodes[k * (n + 1)]);
    prob.l = static_cast<int>(idx.size());
    prob.y = y.data();
    prob.x = rows.data();
  }
};

svm_parameter params(double c, double gamma) {
  svm_parameter p{};
  p.svm_type = C_SVC;
  p.kernel_type = RBF;
  p.gamma = gamma;
  p.C = c;
  p.cache_size = 20;
  p.eps = 1e-3;
  p.shrinking = 1;
  p.probability = 0;
  p.nr_weight = 0;
  return p;
}

struct ModelDeleter {
  void operator()(svm_model* m) const { svm_free_and_destroy_model(&m); }
};
using ModelPtr = std::unique_ptr<svm_model, ModelDeleter>;

ModelPtr fit(const Problem& pr, double c, double gamma) {
  static const QuietLibsvm kQuiet;
  svm_parameter p = params(c, gamma);
  if (const char* err = svm_check_parameter(&pr.prob, &p)) {
    throw UsageError(std::string("libsvm rejected the parameters: ") + err);
  }
  return ModelPtr(svm_train(&pr.prob, &p));
}

std::vector<svm_node> nodes_for(const std::vector<double>& x, const Scaled& sc) {
  std::vector<svm_node> v;
  for (std::size_t i = 0; i < x.size(); ++i)
    v.push_back({static_cast<int>(i + 1), scale1(x[i], sc.lo[i], sc.hi[i])});
  v.push_back({-1, 0.0});
  return v;
}

}  // namespace

double KnifeModel::decision(const double* x) const noexcept {
  const int n = features();
  std::array<double, kMaxFeatures> z{};
  for (int i = 0; i < n; ++i)
    z[static_cast<std::size_t>(i)] =
        scale1(x[i], scale_lo[static_cast<std::size_t>(i)], scale_hi[static_cast<std::size_t>(i)]);
  double sum = -rho;
  const int m = support_vectors();
  for (int k = 0; k < m; ++k) {
    double d2 = 0;
    const double* s = &sv[static_cast<std::size_t>(k * n)];
    for (int i = 0; i < n; ++i) {
      const double d = s[i] - z[static_cast<std::size_t>(i)];
      d2 += d * d;
    }
    sum += coef[static_cast<std::size_t>(k)] * std::exp(-gamma * d2);
  }
  return sum;
}

Prediction KnifeModel::predict(const std::vector<double>& x) const {
  if (static_cast<int>(x.size()) != features()) {
    throw UsageError("the model takes " + std::to_string(features()) + " features, got " +
                     std::to_string(x.size()));
  }
  for (double v : x) {
    if (!std::isfinite(v)) throw UsageError("feature value is not finite");
  }
  Prediction p;
  p.decision = decision(x.data());
  p.y = p.decision > 0 ? 1 : -1;
  return p;
}

KnifeModel train_model(const std::vector<Sample>& train, const FeatureSpec& spec,
                       const GridOptions& grid, TrainReport* report) {
  spec.validate();
  check_trainable(train, grid.folds);
  const std::size_t nf = train.front().x.size();
  if (static_cast<int>(nf) != spec.feature_count() || nf > kMaxFeatures) {
    throw UsageError("samples have " + std::to_string(nf) + " features, the spec " +
                     spec.to_string() + " gives " + std::to_string(spec.feature_count()));
  }
  Scaled sc;
  sc.fit(train);

  // Stratified folds from a seeded shuffle of each class.
  std::vector<int> fold(train.size());
  common::Rng rng(grid.seed);
  for (int cls : {-1, 1}) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < train.size(); ++i) {
      if (train[i].y == cls) idx.push_back(i);
    }
    for (std::size_t i = idx.size(); i > 1; --i) std::swap(idx[i - 1], idx[rng.below(i)]);
    for (std::size_t k = 0; k < idx.size(); ++k)
      fold[idx[k]] = static_cast<int>(k % static_cast<std::size_t>(grid.folds));
  }
  std::vector<std::unique_ptr<Problem>> fold_train;
  std::vector<std::vector<std::size_t>> fold_test;
  for (int f = 0; f < grid.folds; ++f) {
    std::vector<std::size_t> tr, te;
    for (std::size_t i = 0; i < train.size(); ++i) (fold[i] == f ? te : tr).push_back(i);
    fold_train.push_back(std::make_unique<Problem>(train, tr, sc));
    fold_test.push_back(te);
  }
  std::vector<std::vector<svm_node>> test_nodes(train.size());
  for (std::size_t i = 0; i < train.size(); ++i) test_nodes[i] = nodes_for(train[i].x, sc);

  TrainReport rep;
  rep.cv_accuracy = -1;
  for (double lc : grid.log2_c) {
    for (double lg : grid.log2_gamma) {
      int correct = 0;
      for (int f = 0; f < grid.folds; ++f) {
        const Problem& pr = *fold_train[static_cast<std::size_t>(f)];
        // A fold's training part can lack a class when a class has fewer members than folds.
        std::set<double> classes(pr.y.begin(), pr.y.end());
        if (classes.size() < 2) {
          for (std::size_t i : fold_test[static_cast<std::size_t>(f)])
            correct += (train[i].y == static_cast<int>(*classes.begin())) ? 1 : 0;
          continue;
        }
        ModelPtr m = fit(pr, std::exp2(lc), std::exp2(lg));
        for (std::size_t i : fold_test[static_cast<std::size_t>(f)]) {
          correct +=
              static_cast<int>(svm_predict(m.get(), test_nodes[i].data())) == train[i].y ? 1 : 0;
        }
      }
      const double acc = static_cast<double>(correct) / static_cast<double>(train.size());
      ++rep.evaluated;
      if (acc > rep.cv_accuracy + 1e-12) {
        rep.cv_accuracy = acc;
        rep.best_log2_c = lc;
        rep.best_log2_gamma = lg;
      }
    }
  }

  // Final model on the whole training set; copy the support vectors out of libsvm.
  std::vector<std::size_t> all(train.size());
  std::iota(all.begin(), all.end(), 0);
  Problem pr(train, all, sc);
  KnifeModel out;
  out.spec = spec;
  out.scale_lo = sc.lo;
  out.scale_hi = sc.hi;
  out.c = std::exp2(rep.best_log2_c);
  out.gamma = std::exp2(rep.best_log2_gamma);
  ModelPtr m = fit(pr, out.c, out.gamma);
  // libsvm's decision is sum coef K - rho, positive for label[0].
  const double sign = (m->label[0] == 1) ? 1.0 : -1.0;
  out.rho = sign * m->rho[0];
  for (int k = 0; k < m->l; ++k) {
    out.coef.push_back(sign * m->sv_coef[0][k]);
    const svm_node* node = m->SV[k];
    std::vector<double> row(nf, 0.0);
    for (; node->index != -1; ++node) row[static_cast<std::size_t>(node->index - 1)] = node->value;
    out.sv.insert(out.sv.end(), row.begin(), row.end());
  }
  out.cv_accuracy = rep.cv_accuracy;
  out.n_train = static_cast<int>(train.size());
  std::set<std::string> foods;
  for (const auto& s : train) foods.insert(s.food);
  for (const auto& f : foods) out.trained_on += (out.trained_on.empty() ? "" : ",") + f;
  if (report != nullptr) *report = rep;
  return out;
}

double accuracy(const KnifeModel& m, const std::vector<Sample>& samples) {
  if (samples.empty()) return 0;
  int ok = 0;
  for (const auto& s : samples) ok += m.predict(s.x).y == s.y ? 1 : 0;
  return static_cast<double>(ok) / static_cast<double>(samples.size());
}

double libsvm_reference_decision(const std::vector<Sample>& train, const KnifeModel& km,
                                 const std::vector<double>& x) {
  Scaled sc;
  sc.lo = km.scale_lo;
  sc.hi = km.scale_hi;
  std::vector<std::size_t> all(train.size());
  std::iota(all.begin(), all.end(), 0);
  Problem pr(train, all, sc);
  ModelPtr m = fit(pr, km.c, km.gamma);
  const auto nodes = nodes_for(x, sc);
  double dec = 0;
  svm_predict_values(m.get(), nodes.data(), &dec);
  return m->label[0] == 1 ? dec : -dec;
}

// ---------------------------------------------------------------------------------------------
// Model file

std::string KnifeModel::serialize() const {
  std::ostringstream b;
  b << "features " << spec.to_string() << "\n";
  b << "labels serrated fruit\n";
  b << "c " << fmt(c) << "\ngamma " << fmt(gamma) << "\nrho " << fmt(rho) << "\n";
  b << "cv_accuracy " << fmt(cv_accuracy) << "\nn_train " << n_train << "\n";
  b << "trained_on " << (trained_on.empty() ? "-" : trained_on) << "\n";
  b << "scale_lo";
  for (double v : scale_lo) b << ' ' << fmt(v);
  b << "\nscale_hi";
  for (double v : scale_hi) b << ' ' << fmt(v);
  b << "\nsupport_vectors " << support_vectors() << "\n";
  const int n = features();
  for (int k = 0; k < support_vectors(); ++k) {
    b << fmt(coef[static_cast<std::size_t>(k)]);
    for (int i = 0; i < n; ++i) b << ' ' << fmt(sv[static_cast<std::size_t>(k * n + i)]);
    b << "\n";
  }
  b << "end\n";
  const std::string body = b.str();
  return std::string(kMagic) + " v" + std::to_string(kModelVersion) + "\nchecksum fnv1a64 " +
         common::fnv1a64_hex(body) + "\n" + body;
}

KnifeModel KnifeModel::deserialize(const std::string& text, const std::string& src) {
  std::istringstream in(text);
  std::string line;
  int ln = 0;
  auto bad = [&](const std::string& what) -> FormatError {
    return FormatError(src + ":" + std::to_string(ln) + ": " + what);
  };
  auto next = [&]() {
    if (!std::getline(in, line)) {
      ++ln;
      throw bad("file ends early (truncated model)");
    }
    ++ln;
  };
  next();
  const std::string magic = std::string(kMagic) + " v";
  if (line.rfind(magic, 0) != 0) throw bad("not a robocut knife model (expected '" + magic + "N')");
  if (line != magic + std::to_string(kModelVersion)) {
    throw bad("model version '" + line.substr(magic.size()) +
              "' is not supported (this build reads v" + std::to_string(kModelVersion) + ")");
  }
  next();
  const std::string ck = "checksum fnv1a64 ";
  if (line.rfind(ck, 0) != 0) throw bad("missing checksum line");
  const std::string want = line.substr(ck.size());
  const auto body_start = text.find('\n', text.find('\n') + 1) + 1;
  const std::string body = text.substr(body_start);
  if (common::fnv1a64_hex(body) != want) {
    throw FormatError(src + ": checksum mismatch (file says " + want + ", content hashes to " +
                      common::fnv1a64_hex(body) + "): the model is corrupt or truncated");
  }
  KnifeModel m;
  auto num = [&](const std::string& s) {
    double v = 0;
    auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || !std::isfinite(v))
      throw bad("'" + s + "' is not a finite number");
    return v;
  };
  auto field = [&](const std::string& key) {
    next();
    if (line.rfind(key + " ", 0) != 0) throw bad("expected '" + key + "'");
    return line.substr(key.size() + 1);
  };
  try {
    m.spec = FeatureSpec::parse(field("features"));
  } catch (const UsageError& e) {
    throw bad(e.what());
  }
  if (field("labels") != "serrated fruit") throw bad("labels must be 'serrated fruit'");
  m.c = num(field("c"));
  m.gamma = num(field("gamma"));
  m.rho = num(field("rho"));
  m.cv_accuracy = num(field("cv_accuracy"));
  m.n_train = static_cast<int>(num(field("n_train")));
  m.trained_on = field("trained_on");
  auto vec = [&](const std::string& key) {
    std::istringstream v(field(key));
    std::vector<double> out;
    std::string tok;
    while (v >> tok) out.push_back(num(tok));
    return out;
  };
  m.scale_lo = vec("scale_lo");
  m.scale_hi = vec("scale_hi");
  const int nf = m.spec.feature_count();
  if (static_cast<int>(m.scale_lo.size()) != nf || static_cast<int>(m.scale_hi.size()) != nf) {
    throw bad("scaling has " + std::to_string(m.scale_lo.size()) + " features, the spec " +
              std::to_string(nf));
  }
  const int nsv = static_cast<int>(num(field("support_vectors")));
  if (nsv < 1 || nsv > 1000000)
    throw bad("support vector count " + std::to_string(nsv) + " is not plausible");
  for (int k = 0; k < nsv; ++k) {
    next();
    std::istringstream v(line);
    std::string tok;
    std::vector<double> row;
    while (v >> tok) row.push_back(num(tok));
    if (static_cast<int>(row.size()) != nf + 1)
      throw bad("support vector has " + std::to_string(row.size()) + " numbers, expected " +
                std::to_string(nf + 1));
    m.coef.push_back(row[0]);
    m.sv.insert(m.sv.end(), row.begin() + 1, row.end());
  }
  next();
  if (line != "end") throw bad("expected 'end'");
  return m;
}

void KnifeModel::save(const std::string& path) const {
  common::write_file_atomic(path, serialize());
}

KnifeModel KnifeModel::load(const std::string& path, const FeatureSpec* expected) {
  KnifeModel m = deserialize(common::read_file(path), path);
  if (expected != nullptr && !(m.spec == *expected)) {
    throw UsageError("model '" + path + "' was trained on features " + m.spec.to_string() +
                     ", this configuration computes " + expected->to_string() +
                     ": retrain it with robocut-knife train");
  }
  return m;
}

}  // namespace robocut::knife
