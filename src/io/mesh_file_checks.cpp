// Header sanity checks for OFF files, run before assimp parses them: assimp's OFF reader stops
// silently at a short file, and a lying header could make it allocate gigabytes. (PLY meshes are
// read by our own reader, mesh_ply.cpp.)
#include "mesh_file_checks.h"

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "anamorph/core/error.h"

namespace anamorph::mesh_detail {

namespace fs = std::filesystem;

namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

// OFF: assimp's reader stops silently at a short file (and fills missing vertices with zeros), so we
// count the data lines ourselves: the header's vertex and face counts must be present.
}  // namespace

void check_off_counts(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::vector<std::string> tokens;
  // Header: "OFF" (possibly with prefixes C/N/ST/4), then the counts (maybe on the same line).
  auto next_data_line = [&](std::string& out) {
    while (std::getline(in, out)) {
      const auto hash = out.find('#');
      if (hash != std::string::npos) out.resize(hash);
      if (out.find_first_not_of(" \t\r") != std::string::npos) return true;
    }
    return false;
  };
  if (!next_data_line(line)) throw FormatError("cannot read mesh " + quoted(path) + ": no OFF header");
  std::istringstream head(line);
  std::string magic;
  head >> magic;
  if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF")
    throw FormatError("cannot read mesh " + quoted(path) + ": first word is '" + magic.substr(0, 40) +
                      "', not OFF");
  long long nv = -1, nf = -1;
  if (!(head >> nv >> nf)) {
    if (!next_data_line(line))
      throw FormatError("cannot read mesh " + quoted(path) + ": OFF header has no vertex/face counts");
    std::istringstream counts(line);
    if (!(counts >> nv >> nf))
      throw FormatError("cannot read mesh " + quoted(path) + ": bad OFF counts line '" + line.substr(0, 80) +
                        "'");
  }
  if (nv < 0 || nf < 0)
    throw FormatError("cannot read mesh " + quoted(path) + ": negative OFF counts (" + std::to_string(nv) +
                      " vertices, " + std::to_string(nf) + " faces)");
  const auto size = static_cast<long long>(fs::file_size(path));
  if (nv * 6 + nf * 7 > size + 16)
    throw FormatError("cannot read mesh " + quoted(path) + ": the header announces " + std::to_string(nv) +
                      " vertices and " + std::to_string(nf) + " faces, more than its " +
                      std::to_string(size) + " bytes can hold");
  long long lines = 0;
  while (lines < nv + nf && next_data_line(line)) ++lines;
  if (lines < nv + nf)
    throw FormatError("cannot read mesh " + quoted(path) + ": truncated: the header announces " +
                      std::to_string(nv) + " vertices and " + std::to_string(nf) + " faces but only " +
                      std::to_string(lines) + " data lines follow");
}

}  // namespace anamorph::mesh_detail
