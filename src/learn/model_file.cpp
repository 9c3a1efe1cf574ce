#include "robocut/learn/model_file.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <type_traits>

#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

namespace robocut::learn {

static_assert(
    std::endian::native == std::endian::little,
    "model files store little-endian floats and doubles; add a byte swap for this target");
static_assert(std::is_same_v<Real, float>, "model files v2 store the networks as floats");

namespace {

std::string sizes_text(const std::vector<int>& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? " " : "") + std::to_string(s[i]);
  return out;
}

template <class T>
void put(std::string& out, const T* v, std::size_t n) {
  const auto at = out.size();
  out.resize(at + n * sizeof(T));
  std::memcpy(out.data() + at, v, n * sizeof(T));
}

}  // namespace

std::string serialize_model(const Ppo& ppo, const ModelInfo& info, bool with_optimizer) {
  const Ppo& p = ppo;
  const Mlp& actor = ppo.actor().net();
  const Mlp& critic = ppo.critic();
  std::string data;
  put(data, actor.params().data(), static_cast<std::size_t>(actor.num_params()));
  put(data, critic.params().data(), static_cast<std::size_t>(critic.num_params()));
  const ObsNorm& nm = ppo.actor().norm();
  put(data, nm.mean.data(), kObsDim);
  put(data, nm.m2.data(), kObsDim);
  put(data, &nm.count, 1);
  if (with_optimizer) {
    put(data, p.actor_adam().m().data(), static_cast<std::size_t>(actor.num_params()));
    put(data, p.actor_adam().v().data(), static_cast<std::size_t>(actor.num_params()));
    put(data, p.critic_adam().m().data(), static_cast<std::size_t>(critic.num_params()));
    put(data, p.critic_adam().v().data(), static_cast<std::size_t>(critic.num_params()));
  }
  auto clean = [](const std::string& s) {
    std::string o = s.empty() ? "-" : s;
    for (char& c : o)
      if (c == '\n' || c == '\r' || c == ' ') c = '_';
    return o;
  };
  std::ostringstream h;
  h << "actor " << sizes_text(actor.sizes()) << "\n";
  h << "critic " << sizes_text(critic.sizes()) << "\n";
  h << "knife " << clean(info.knife) << "\n";
  h << "trained_on " << clean(info.trained_on) << "\n";
  h << "slices " << info.slices << "\n";
  h << "episodes " << ppo.episodes << "\n";
  h << "epochs " << ppo.epochs_total << "\n";
  h << "seed " << ppo.config().seed << "\n";
  h << "optimizer " << (with_optimizer ? 1 : 0) << "\n";
  h << "adam_steps " << p.actor_adam().steps() << " " << p.critic_adam().steps() << "\n";
  // Optional (a model trained from scratch has no such line): its schedule runs from
  // fine_tune_learning_rate.
  if (ppo.fine_tuning()) h << "fine_tuning 1\n";
  h << "data " << data.size() << "\n";
  const std::string body = h.str() + data;
  return std::string(kModelMagic) + " v" + std::to_string(kModelFileVersion) +
         "\nchecksum fnv1a64 " + common::fnv1a64_hex(body) + "\n" + body;
}

ModelInfo deserialize_model(const std::string& bytes, const std::string& src, Ppo& ppo) {
  std::size_t pos = 0;
  int ln = 0;
  auto bad = [&](const std::string& what) {
    return FormatError(src + ":" + std::to_string(ln) + ": " + what);
  };
  auto line = [&]() -> std::string {
    ++ln;
    const auto nl = bytes.find('\n', pos);
    if (nl == std::string::npos) throw bad("file ends early (truncated model)");
    std::string l = bytes.substr(pos, nl - pos);
    pos = nl + 1;
    return l;
  };
  const std::string magic = std::string(kModelMagic) + " v";
  int version = 0;
  {
    const std::string first = line();
    if (first.rfind(magic, 0) != 0)
      throw bad("not a robocut PPO model (expected '" + magic + "N' on the first line)");
    const std::string ver = first.substr(magic.size());
    for (int v = kModelFileOldestVersion; v <= kModelFileVersion; ++v)
      if (ver == std::to_string(v)) version = v;
    if (version == 0)
      throw bad("model version '" + ver + "' is not supported (this build reads v" +
                std::to_string(kModelFileOldestVersion) + " to v" +
                std::to_string(kModelFileVersion) + ")");
  }
  {
    const std::string ck = line();
    const std::string key = "checksum fnv1a64 ";
    if (ck.rfind(key, 0) != 0) throw bad("missing checksum line");
    const std::string want = ck.substr(key.size());
    const std::string_view body(bytes.data() + pos, bytes.size() - pos);
    if (common::fnv1a64_hex(body) != want)
      throw FormatError(src + ": checksum mismatch (file says " + want + ", content hashes to " +
                        common::fnv1a64_hex(body) + "): the model is corrupt or truncated");
  }
  auto field = [&](const std::string& key) {
    const std::string l = line();
    if (l.rfind(key + " ", 0) != 0) throw bad("expected '" + key + " ...'");
    return l.substr(key.size() + 1);
  };
  auto integer = [&](const std::string& s) {
    long long v = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || v < 0)
      throw bad("'" + s + "' is not a non-negative integer");
    return v;
  };
  const Mlp& actor = ppo.actor().net();
  const Mlp& critic = ppo.critic();
  const std::string a = field("actor"), c = field("critic");
  if (a != sizes_text(actor.sizes()) || c != sizes_text(critic.sizes())) {
    throw bad("network shape actor '" + a + "', critic '" + c + "' does not match the one " +
              "[learn] builds (actor '" + sizes_text(actor.sizes()) + "', critic '" +
              sizes_text(critic.sizes()) + "')");
  }
  ModelInfo info;
  info.knife = field("knife");
  info.trained_on = field("trained_on");
  info.slices = integer(field("slices"));
  const auto episodes = integer(field("episodes"));
  const auto epochs = integer(field("epochs"));
  (void)integer(field("seed"));
  const auto opt = integer(field("optimizer"));
  if (opt > 1) throw bad("optimizer must be 0 or 1");
  std::istringstream steps(field("adam_steps"));
  long long sa = 0, sc = 0;
  if (!(steps >> sa >> sc) || sa < 0 || sc < 0) throw bad("adam_steps needs two counts");
  bool fine_tuning = false;
  std::string next = line();
  if (next.rfind("fine_tuning ", 0) == 0) {
    if (next != "fine_tuning 1") throw bad("fine_tuning must be 1 when present");
    fine_tuning = true;
    next = line();
  }
  if (next.rfind("data ", 0) != 0) throw bad("expected 'data ...'");
  const auto nbytes = static_cast<std::size_t>(integer(next.substr(5)));
  const auto na = static_cast<std::size_t>(actor.num_params());
  const auto nc = static_cast<std::size_t>(critic.num_params());
  // v1 stores everything as doubles; v2 the networks and moments as floats.
  const std::size_t real_size = version == 1 ? sizeof(double) : sizeof(float);
  const std::size_t n_real = na + nc + (opt ? 2 * (na + nc) : 0);
  const std::size_t want = n_real * real_size + (2 * kObsDim + 1) * sizeof(double);
  if (nbytes != want)
    throw bad("data holds " + std::to_string(nbytes) + " bytes, the header's shapes need " +
              std::to_string(want));
  if (bytes.size() - pos != nbytes)
    throw bad("data section has " + std::to_string(bytes.size() - pos) + " bytes, header says " +
              std::to_string(nbytes));
  // Decode into staging buffers, checking every value, before anything in `ppo` changes.
  std::size_t at = pos, index = 0;
  auto reals = [&](std::size_t n) {
    std::vector<Real> out(n);
    for (std::size_t i = 0; i < n; ++i, ++index) {
      double d = 0;
      if (version == 1) {
        std::memcpy(&d, bytes.data() + at, sizeof(double));
        at += sizeof(double);
        if (std::isfinite(d) && std::abs(d) > static_cast<double>(std::numeric_limits<Real>::max()))
          throw bad("value " + std::to_string(index) + " of the data (" + std::to_string(d) +
                    ") is beyond a float's range");
      } else {
        float f = 0;
        std::memcpy(&f, bytes.data() + at, sizeof(float));
        at += sizeof(float);
        d = static_cast<double>(f);
      }
      if (!std::isfinite(d))
        throw bad("value " + std::to_string(index) + " of the data is not finite");
      out[i] = static_cast<Real>(d);
    }
    return out;
  };
  auto doubles = [&](double* dst, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i, ++index) {
      std::memcpy(dst + i, bytes.data() + at, sizeof(double));
      at += sizeof(double);
      if (!std::isfinite(dst[i]))
        throw bad("value " + std::to_string(index) + " of the data is not finite");
    }
  };
  const std::vector<Real> actor_p = reals(na), critic_p = reals(nc);
  ObsNorm nm;
  doubles(nm.mean.data(), kObsDim);
  doubles(nm.m2.data(), kObsDim);
  doubles(&nm.count, 1);
  std::vector<Real> am, av, cm, cv;
  if (opt) {
    am = reals(na);
    av = reals(na);
    cm = reals(nc);
    cv = reals(nc);
  }
  // Everything checked: now replace (nothing above touched `ppo`).
  auto take = [](Real* dst, const std::vector<Real>& from) {
    std::memcpy(dst, from.data(), from.size() * sizeof(Real));
  };
  take(ppo.actor().net().params().data(), actor_p);
  take(ppo.critic().params().data(), critic_p);
  ppo.actor().norm() = nm;
  if (opt) {
    take(ppo.actor_adam().m().data(), am);
    take(ppo.actor_adam().v().data(), av);
    take(ppo.critic_adam().m().data(), cm);
    take(ppo.critic_adam().v().data(), cv);
    ppo.actor_adam().set_steps(sa);
    ppo.critic_adam().set_steps(sc);
  } else {
    ppo.actor_adam() = Adam(static_cast<Eigen::Index>(na));
    ppo.critic_adam() = Adam(static_cast<Eigen::Index>(nc));
  }
  ppo.episodes = episodes;
  ppo.epochs_total = epochs;
  ppo.set_fine_tuning(fine_tuning);
  // Sampling continues deterministically from the seed and the episodes already trained.
  ppo.rng().reseed(static_cast<std::uint64_t>(ppo.config().seed) * 0x9E3779B97F4A7C15ULL +
                   static_cast<std::uint64_t>(episodes) * 0xBF58476D1CE4E5B9ULL + 7);
  return info;
}

void save_model(const std::string& path, const Ppo& ppo, const ModelInfo& info,
                bool with_optimizer) {
  common::write_file_atomic(path, serialize_model(ppo, info, with_optimizer));
}

ModelInfo load_model(const std::string& path, Ppo& ppo) {
  return deserialize_model(common::read_file(path), path, ppo);
}

ModelInfo load_model_to_train(const std::string& path, Ppo& ppo) {
  ModelInfo info = load_model(path, ppo);
  // No optimiser state in the file: deserialize_model left fresh optimisers (no steps).
  if (ppo.actor_adam().steps() == 0 && ppo.critic_adam().steps() == 0) ppo.restart_schedule();
  return info;
}

}  // namespace robocut::learn
