// Parsing of studio session scripts.
#include "anamorph/studio/script.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "anamorph/core/error.h"
#include "anamorph/studio/file_browser.h"

namespace anamorph::studio {

namespace {

struct Arity {
  size_t min, max;
  int numeric_from, numeric_to;  // args [from, to) must be numbers (-1: none)
};

const std::map<std::string, Arity>& commands() {
  static const std::map<std::string, Arity> table = {
      {"open", {1, 1, -1, -1}},
      {"view", {2, 2, 0, 2}},
      {"layer-view", {0, 0, -1, -1}},
      {"new-layer", {0, 1, -1, -1}},
      {"select-layer", {1, 1, 0, 1}},
      {"add-handle", {2, 2, 0, 2}},
      {"drag-handle", {3, 4, 0, 4}},
      {"remove-handle", {1, 1, 0, 1}},
      {"width", {2, 2, 0, 2}},
      {"depth", {1, 2, -1, -1}},
      {"enable", {1, 1, 0, 1}},
      {"disable", {1, 1, 0, 1}},
      {"delete-layer", {1, 1, 0, 1}},
      {"duplicate-layer", {1, 1, 0, 1}},
      {"move-layer", {2, 2, 0, 2}},
      {"rename", {2, 2, 0, 1}},
      {"undo", {0, 0, -1, -1}},
      {"redo", {0, 0, -1, -1}},
      {"maximize", {1, 1, -1, -1}},
      {"restore", {0, 0, -1, -1}},
      {"screenshot", {2, 2, -1, -1}},
      {"save", {1, 1, -1, -1}},
      {"time-frames", {1, 1, 0, 1}},
      {"expect-layers", {1, 1, 0, 1}},
      {"expect-handles", {1, 1, 0, 1}},
      {"wait", {1, 1, 0, 1}},
      {"bake", {1, 1, -1, -1}},
      {"reference", {1, 2, 1, 2}},
      {"up", {1, 1, -1, -1}},
      {"turntable", {2, 2, 1, 2}},
      {"quit", {0, 0, -1, -1}},
      {"field", {1, 1, -1, -1}},
      {"expect-uploads", {1, 1, 0, 1}},
      {"lasso", {3, 10000, -1, -1}},
      {"pick", {2, 2, 0, 2}},
      {"select", {1, 2, 1, 2}},
      {"mirror-handle", {1, 3, 0, 1}},
      {"mirror-layer", {1, 2, 0, 1}},
      {"add-turn-layer", {0, 3, 0, 3}},
      {"expect-turn", {1, 1, 0, 1}},
      {"add-bone", {4, 5, 0, 5}},
      {"add-cage", {3, 10000, -1, -1}},
      {"add-cut", {2, 10000, -1, -1}},
      {"drag-bone-tip", {3, 3, 0, 3}},
      {"expect-shapes", {3, 3, 0, 3}},
      {"clear-region", {0, 0, -1, -1}},
      {"expect-region", {1, 1, -1, -1}},
      {"double-click", {3, 3, 1, 3}},
      {"frame-region", {0, 0, -1, -1}},
      {"frame-all", {0, 0, -1, -1}},
      {"expect-target", {4, 4, 0, 4}},
      {"zoom", {1, 1, 0, 1}},
      {"expect-weight", {3, 3, 0, 3}},
      {"browse", {1, 2, 1, 2}},
      {"browse-cd", {1, 1, -1, -1}},
      {"browse-pick", {1, 1, -1, -1}},
      {"browse-here", {0, 0, -1, -1}},
      {"browse-confirm", {1, 1, -1, -1}},
      {"browse-filter", {1, 1, 0, 1}},
      {"browse-hidden", {1, 1, -1, -1}},
      {"browse-cancel", {0, 0, -1, -1}},
      {"expect-browse", {0, 10000, -1, -1}},
      {"shot-key", {0, 1, 0, 1}},
      {"shot-time", {1, 1, 0, 1}},
      {"shot-move", {2, 2, 0, 2}},
      {"shot-delete", {1, 1, 0, 1}},
      {"shot-play", {0, 0, -1, -1}},
      {"shot-pause", {0, 0, -1, -1}},
      {"shot-interpolation", {1, 1, -1, -1}},
      {"shot-load", {1, 1, -1, -1}},
      {"shot-save", {1, 1, -1, -1}},
      {"shot-save-nerfstudio", {1, 1, -1, -1}},
      {"expect-keys", {1, 1, 0, 1}},
      {"expect-shot-camera", {2, 2, 0, 2}},
      {"clip", {1, 1, -1, -1}},
      {"time", {1, 1, 0, 1}},
      {"fps", {1, 1, 0, 1}},
      {"play", {0, 0, -1, -1}},
      {"pause", {0, 0, -1, -1}},
      {"loop", {1, 1, -1, -1}},
      {"anchor", {1, 1, -1, -1}},
      {"expect-time", {2, 2, 0, 2}},
      {"expect-anchor", {1, 1, -1, -1}},
      {"expect-layer-pose", {2, 2, 1, 2}},
      {"expect-anchor-view", {3, 3, 0, 3}},
  };
  return table;
}

[[noreturn]] void fail(const std::string& what, int line, const std::string& msg) {
  throw FormatError(what + ", line " + std::to_string(line) + ": " + msg);
}

}  // namespace

double ScriptCommand::number(size_t i) const {
  if (i >= args.size()) fail("script", line, name + ": missing argument " + std::to_string(i + 1));
  char* end = nullptr;
  const double v = std::strtod(args[i].c_str(), &end);
  if (end == args[i].c_str() || *end != '\0' || !std::isfinite(v))
    fail("script", line, name + ": '" + args[i] + "' is not a finite number");
  return v;
}

int ScriptCommand::integer(size_t i) const {
  const double v = number(i);
  if (v < 0 || v != std::floor(v) || v > 1e9)
    fail("script", line, name + ": '" + args[i] + "' is not an index ≥ 0");
  return static_cast<int>(v);
}

Eigen::Vector2d ScriptCommand::point(size_t i) const {
  if (i >= args.size()) fail("script", line, name + ": missing argument " + std::to_string(i + 1));
  const std::string& a = args[i];
  const size_t comma = a.find(',');
  char* end = nullptr;
  const double x = comma == std::string::npos ? NAN : std::strtod(a.c_str(), &end);
  const bool x_ok = comma != std::string::npos && comma > 0 && end == a.c_str() + comma;
  const double y = x_ok ? std::strtod(a.c_str() + comma + 1, &end) : NAN;
  if (!x_ok || end == a.c_str() + comma + 1 || *end != '\0' || !std::isfinite(x) || !std::isfinite(y))
    fail("script", line, name + ": '" + a + "' is not a point X,Y");
  return {x, y};
}

std::vector<ScriptCommand> parse_script(const std::string& text, const std::string& what) {
  std::vector<ScriptCommand> out;
  std::istringstream in(text);
  std::string raw;
  int line = 0;
  while (std::getline(in, raw)) {
    ++line;
    if (const size_t hash = raw.find('#'); hash != std::string::npos) raw.resize(hash);
    std::istringstream words(raw);
    ScriptCommand c;
    c.line = line;
    if (!(words >> c.name)) continue;
    for (std::string w; words >> w;) c.args.push_back(w);
    const auto it = commands().find(c.name);
    if (it == commands().end()) fail(what, line, "unknown command '" + c.name + "'");
    const Arity& a = it->second;
    if (c.args.size() < a.min || c.args.size() > a.max)
      fail(what, line,
           c.name + " takes " + std::to_string(a.min) + (a.max != a.min ? ".." + std::to_string(a.max) : "") +
               " arguments, got " + std::to_string(c.args.size()));
    for (int i = a.numeric_from; i >= 0 && i < a.numeric_to && static_cast<size_t>(i) < c.args.size(); ++i) {
      try {
        c.number(static_cast<size_t>(i));
      } catch (const FormatError& e) {
        fail(what, line, c.name + ": '" + c.args[static_cast<size_t>(i)] + "' is not a finite number");
      }
    }
    if (c.name == "depth" && c.args.size() == 1 && c.args[0] != "off")
      fail(what, line, "depth takes NEAR FAR or 'off'");
    if (c.name == "depth" && c.args.size() == 2) c.number(0), c.number(1);
    if (c.name == "select" && c.args[0] != "grabcut" && c.args[0] != "connected")
      fail(what, line, "select takes grabcut or connected, got '" + c.args[0] + "'");
    if (c.name == "mirror-handle" && c.args.size() == 2)
      fail(what, line, "mirror-handle takes I [auto | X,Y X,Y]");
    if (c.name == "mirror-handle" && c.args.size() == 2 + 1) c.point(1), c.point(2);
    if (c.name == "mirror-handle" && c.args.size() == 1 + 1 && c.args[1] != "auto")
      fail(what, line, "mirror-handle takes I [auto | X,Y X,Y]");
    if (c.name == "lasso" || c.name == "add-cage" || c.name == "add-cut")
      for (size_t i = 0; i < c.args.size(); ++i) c.point(i);
    if (c.name == "expect-region" && c.args[0] != "none" && c.args[0] != "polygon" && c.args[0] != "pick" &&
        c.args[0] != "mask")
      fail(what, line, "expect-region takes none, polygon, pick or mask, got '" + c.args[0] + "'");
    if (c.name == "zoom" && !(c.number(0) > 0)) fail(what, line, "zoom takes a factor > 0");
    if (c.name == "browse") {
      try {
        const BrowsePurpose p = parse_browse_purpose(c.args[0]);
        if (c.args.size() > 1 && p != BrowsePurpose::kExport && p != BrowsePurpose::kReference)
          fail(what, line, "browse " + c.args[0] + " takes no second argument");
        if (c.args.size() > 1 && p == BrowsePurpose::kExport) c.integer(1);
      } catch (const InputError& e) {
        fail(what, line, e.what());
      }
    }
    if (c.name == "shot-interpolation" && c.args[0] != "smooth" && c.args[0] != "linear" &&
        c.args[0] != "step")
      fail(what, line, "shot-interpolation takes smooth, linear or step, got '" + c.args[0] + "'");
    if ((c.name == "browse-confirm" && c.args[0] != "yes" && c.args[0] != "no") ||
        ((c.name == "browse-hidden" || c.name == "loop") && c.args[0] != "on" && c.args[0] != "off"))
      fail(what, line,
           c.name + " takes " + (c.name == "browse-confirm" ? "yes or no" : "on or off") + ", got '" +
               c.args[0] + "'");
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<ScriptCommand> load_script(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open script '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_script(ss.str(), "script '" + path + "'");
}

}  // namespace anamorph::studio
