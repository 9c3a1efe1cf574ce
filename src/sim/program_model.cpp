#include "robocut/sim/program_model.hpp"

#include <algorithm>
#include <cctype>
#include <regex>
#include <sstream>
#include <vector>

namespace robocut::sim {

namespace {

std::string strip_comment(const std::string& l) {
  bool in_str = false;
  for (std::size_t i = 0; i < l.size(); ++i) {
    if (l[i] == '"') in_str = !in_str;
    if (l[i] == '#' && !in_str) return l.substr(0, i);
  }
  return l;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

bool starts_word(const std::string& s, const char* w) {
  const std::string k(w);
  return s.rfind(k, 0) == 0 &&
         (s.size() == k.size() || s[k.size()] == ' ' || s[k.size()] == ':' || s[k.size()] == '(');
}

ProgramError syntax_error(int line, const std::string& raw) {
  return {line, 1, "syntax_error_on_line:" + std::to_string(line) + ":" + raw};
}

}  // namespace

ParsedProgram parse_program(const std::string& text) {
  ParsedProgram out;
  std::istringstream in(text);
  std::string raw;
  int line_no = 0;
  // Open blocks: what closes them is `end` (def, thread, while, if/elif/else, for).
  std::vector<std::string> blocks;
  bool seen_def = false;
  std::string code;  // comment-free text of the program, for the model
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string l = trim(strip_comment(raw));
    if (l.empty()) continue;
    if (out.complete) {
      // Text after the program's end: the controller compiles it as a new program.
      out.error = syntax_error(line_no, raw);
      return out;
    }
    code += l + "\n";
    int depth = 0;
    for (char c : l) {
      if (c == '(' || c == '[') ++depth;
      if (c == ')' || c == ']') --depth;
      if (depth < 0) break;
    }
    if (depth != 0) {
      out.error = syntax_error(line_no, raw);
      return out;
    }
    if (!seen_def) {
      static const std::regex def(R"(^def\s+([A-Za-z_]\w*)\s*\(\s*\)\s*:$)");
      std::smatch m;
      if (!std::regex_match(l, m, def)) {
        out.error = syntax_error(line_no, raw);
        return out;
      }
      out.model.name = m[1];
      blocks.emplace_back("def");
      seen_def = true;
      continue;
    }
    const bool opens = starts_word(l, "def") || starts_word(l, "thread") ||
                       starts_word(l, "while") || starts_word(l, "if") || starts_word(l, "for");
    const bool continues = starts_word(l, "elif") || starts_word(l, "else");
    if (opens || continues) {
      if (l.back() != ':') {
        out.error = syntax_error(line_no, raw);
        return out;
      }
      if (continues) {
        if (blocks.empty() || blocks.back() != "if") {
          out.error = syntax_error(line_no, raw);
          return out;
        }
        continue;
      }
      blocks.emplace_back(starts_word(l, "if") ? "if" : "block");
      continue;
    }
    if (l == "end") {
      if (blocks.empty()) {
        out.error = syntax_error(line_no, raw);
        return out;
      }
      blocks.pop_back();
      if (blocks.empty()) out.complete = true;
      continue;
    }
    if (l.back() == ':') {  // a colon ends only the block openers above
      out.error = syntax_error(line_no, raw);
      return out;
    }
  }
  if (!seen_def) return out;  // nothing yet
  // The facts of the contract, from the code.
  auto& m = out.model;
  std::smatch g;
  static const std::regex token(R"(SESSION_TOKEN\s*=\s*(-?\d+))");
  if (std::regex_search(code, g, token)) {
    m.token_rule = true;
    m.token = static_cast<std::int32_t>(std::stol(g[1]));
  } else if (code.find("SESSION_TOKEN") != std::string::npos && out.complete) {
    out.error = ProgramError{1, 1, "compile_error_name_not_found:SESSION_TOKEN:"};
    return out;
  }
  static const std::regex decel(R"(STOP_DECEL\s*=\s*([0-9.eE+-]+))");
  if (std::regex_search(code, g, decel)) m.stop_decel_mps2 = std::stod(g[1]);
  static const std::regex watchdog(
      R"re(rtde_set_watchdog\(\s*"input_int_register_25"\s*,\s*([A-Za-z_]\w*|[0-9.eE+-]+)\s*[,)])re");
  if (std::regex_search(code, g, watchdog)) {
    std::string f = g[1];
    if (std::isalpha(static_cast<unsigned char>(f[0])) || f[0] == '_') {
      // A variable: the value the program assigns it (URScript evaluates the argument).
      const std::regex assign("\\b" + f + R"(\s*=\s*([0-9.eE+-]+))");
      std::smatch a;
      if (!std::regex_search(code, a, assign)) {
        if (!out.complete) return out;  // more text to come
        out.error = ProgramError{1, 1, "compile_error_name_not_found:" + f + ":"};
        return out;
      }
      f = a[1];
    }
    try {
      const double hz = std::stod(f);
      if (!(hz > 0)) throw std::invalid_argument("not positive");
      m.watchdog_s = 1.0 / hz;
    } catch (const std::exception&) {
      out.error = ProgramError{1, 1, "rtde_set_watchdog: invalid min_frequency " + f};
      return out;
    }
  }
  // Moves run in a thread when a thread body holds them and the main loop starts it.
  static const std::regex thread_move(R"(thread\s+\w+\s*\(\s*\)\s*:[\s\S]*?move[lj]\()");
  static const std::regex run(R"(\brun\s+\w+\s*\(\s*\))");
  m.moves_block = !(std::regex_search(code, thread_move) && std::regex_search(code, run));
  static const std::regex speedl(
      R"(speedl\(\[[^\]]*\]\s*,\s*[^,]+,\s*(get_steptime\(\)|[0-9.eE+-]+)\s*\))");
  if (std::regex_search(code, g, speedl)) {
    const std::string t = trim(g[1]);
    if (t == "get_steptime()") {
      m.speedl_block_s = 0.002;
    } else {
      try {
        m.speedl_block_s = std::max(0.002, std::stod(t));
      } catch (const std::exception&) {
        m.speedl_block_s = 0.002;  // an expression: one cycle at least, as the controller
      }
    }
  }
  return out;
}

}  // namespace robocut::sim
