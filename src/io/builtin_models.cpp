// Built-in model names (see anamorph/io/builtin_models.h).
#include "anamorph/io/builtin_models.h"

#include <algorithm>

#include "anamorph/core/error.h"
#include "anamorph/model/demo_character.h"

namespace anamorph {

namespace {

// "demo:N" / "demo-splats:N": the splat bunny with N Gaussians. Returns the base name and sets count
// (0 when the name has no count); not a built-in name: "".
std::string builtin_base(const std::string& name, std::string* count) {
  if (count) count->clear();
  if (name == "demo" || name == "demo-splats" || name == "demo-mesh" || name == "demo-character") return name;
  for (const char* base : {"demo:", "demo-splats:"}) {
    const std::string b(base);
    if (name.compare(0, b.size(), b) == 0) {
      if (count) *count = name.substr(b.size());
      return b.substr(0, b.size() - 1);
    }
  }
  return "";
}

}  // namespace

bool is_builtin_model(const std::string& name) { return !builtin_base(name, nullptr).empty(); }

std::string builtin_model_name(size_t splat_count) { return "demo:" + std::to_string(splat_count); }

Model load_model_or_builtin(const std::string& name, const DemoOptions& demo,
                            const SplatReadOptions& splat_options, ModelReadInfo* read_info) {
  std::string count;
  const std::string base = builtin_base(name, &count);
  DemoOptions options = demo;
  if (!base.empty() && name != base) {  // "demo:N": the count is the model's own, it wins over the options
    const bool digits = !count.empty() && count.size() <= 9 &&
                        std::all_of(count.begin(), count.end(), [](char c) { return c >= '0' && c <= '9'; });
    const size_t n = digits ? std::stoul(count) : 0;
    if (n < 1 || n > 50'000'000)
      throw InputError("built-in model '" + name +
                       "': the splat count after ':' must be a whole number from 1 to 50000000");
    options.splat_count = n;
  }
  ModelReadInfo local;
  ModelReadInfo* info = read_info ? read_info : &local;
  Model m = base == "demo-character" ? make_demo_character(options)
            : !base.empty()          ? make_demo_model(base != "demo-mesh", options)
                                     : load_model(name, splat_options, info);
  if (m.empty() && info->defects.dropped > 0)
    throw InputError("model '" + name + "' is empty: all its " + std::to_string(info->defects.dropped) +
                     " splats have a non-finite or absurd position, scale or opacity and were dropped");
  if (m.empty()) throw InputError("model '" + name + "' is empty");
  return m;
}

}  // namespace anamorph
