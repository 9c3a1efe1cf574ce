#include "robocut/learn/model_file.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <sstream>

#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

namespace robocut::learn {

static_assert(std::endian::native == std::endian::little,
              "model files store little-endian doubles; add a byte swap for this target");

namespace {

std::string sizes_text(const std::vector<int>& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? " " : "") + std::to_string(s[i]);
  return out;
}

void put(std::string& out, const double* v, std::size_t n) {
  const auto at = out.size();
  out.resize(at + n * sizeof(double));
  std::memcpy(out.data() + at, v, n * sizeof(double));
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
  {
    const std::string first = line();
    if (first.rfind(magic, 0) != 0)
      throw bad("not a robocut PPO model (expected '" + magic + "N' on the first line)");
    if (first != magic + std::to_string(kModelFileVersion))
      throw bad("model version '" + first.substr(magic.size()) +
                "' is not supported (this build reads v" + std::to_string(kModelFileVersion) + ")");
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
  const auto nbytes = static_cast<std::size_t>(integer(field("data")));
  const auto na = static_cast<std::size_t>(actor.num_params());
  const auto nc = static_cast<std::size_t>(critic.num_params());
  const std::size_t want = (na + nc + 2 * kObsDim + 1 + (opt ? 2 * (na + nc) : 0)) * sizeof(double);
  if (nbytes != want)
    throw bad("data holds " + std::to_string(nbytes) + " bytes, the header's shapes need " +
              std::to_string(want));
  if (bytes.size() - pos != nbytes)
    throw bad("data section has " + std::to_string(bytes.size() - pos) + " bytes, header says " +
              std::to_string(nbytes));
  std::vector<double> v(nbytes / sizeof(double));
  std::memcpy(v.data(), bytes.data() + pos, nbytes);
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw bad("value " + std::to_string(i) + " of the data is not finite");
  // Everything checked: now replace (nothing above touched `ppo`).
  std::size_t k = 0;
  auto take = [&](double* dst, std::size_t n) {
    std::memcpy(dst, v.data() + k, n * sizeof(double));
    k += n;
  };
  take(ppo.actor().net().params().data(), na);
  take(ppo.critic().params().data(), nc);
  ObsNorm& nm = ppo.actor().norm();
  take(nm.mean.data(), kObsDim);
  take(nm.m2.data(), kObsDim);
  take(&nm.count, 1);
  if (opt) {
    take(ppo.actor_adam().m().data(), na);
    take(ppo.actor_adam().v().data(), na);
    take(ppo.critic_adam().m().data(), nc);
    take(ppo.critic_adam().v().data(), nc);
    ppo.actor_adam().set_steps(sa);
    ppo.critic_adam().set_steps(sc);
  } else {
    ppo.actor_adam() = Adam(static_cast<Eigen::Index>(na));
    ppo.critic_adam() = Adam(static_cast<Eigen::Index>(nc));
  }
  ppo.episodes = episodes;
  ppo.epochs_total = epochs;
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

}  // namespace robocut::learn
