// Header sanity checks for mesh files, run before assimp parses them: assimp's OFF reader stops
// silently at a short file, and a lying PLY/OFF header could make a reader allocate gigabytes.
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


std::string read_prefix(const fs::path& path, size_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  std::string s(max_bytes, '\0');
  in.read(s.data(), static_cast<std::streamsize>(max_bytes));
  s.resize(static_cast<size_t>(in.gcount()));
  return s;
}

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
      throw FormatError("cannot read mesh " + quoted(path) + ": bad OFF counts line '" +
                        line.substr(0, 80) + "'");
  }
  if (nv < 0 || nf < 0)
    throw FormatError("cannot read mesh " + quoted(path) + ": negative OFF counts (" +
                      std::to_string(nv) + " vertices, " + std::to_string(nf) + " faces)");
  const auto size = static_cast<long long>(fs::file_size(path));
  if (nv * 6 + nf * 7 > size + 16)
    throw FormatError("cannot read mesh " + quoted(path) + ": the header announces " +
                      std::to_string(nv) + " vertices and " + std::to_string(nf) +
                      " faces, more than its " + std::to_string(size) + " bytes can hold");
  long long lines = 0;
  while (lines < nv + nf && next_data_line(line)) ++lines;
  if (lines < nv + nf)
    throw FormatError("cannot read mesh " + quoted(path) + ": truncated: the header announces " +
                      std::to_string(nv) + " vertices and " + std::to_string(nf) +
                      " faces but only " + std::to_string(lines) + " data lines follow");
}

// PLY: the element counts times the smallest possible row must fit in the body, so that a lying
// header cannot make the reader allocate gigabytes.
void check_ply_counts(const fs::path& path, uintmax_t file_size) {
  const std::string prefix = read_prefix(path, 64 * 1024);
  const auto end = prefix.find("end_header");
  if (prefix.rfind("ply", 0) != 0 || end == std::string::npos)
    throw FormatError("cannot read mesh " + quoted(path) + ": not a PLY file (no 'ply ... end_header')");
  std::istringstream header(prefix.substr(0, end));
  std::string line;
  bool ascii = false;
  long double needed = 0;
  long long count = 0;
  long double row = 0;
  auto type_size = [](const std::string& t) -> int {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "double" || t == "float64") return 8;
    return 4;
  };
  while (std::getline(header, line)) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      std::string f;
      ls >> f;
      ascii = f == "ascii";
    } else if (word == "element") {
      needed += static_cast<long double>(count) * row;
      std::string name;
      count = 0;
      row = 0;
      ls >> name >> count;
      if (count < 0)
        throw FormatError("cannot read mesh " + quoted(path) + ": element '" + name +
                          "' has a negative count");
    } else if (word == "property") {
      std::string t;
      ls >> t;
      if (t == "list") ls >> t;  // only the count is certain to be there
      row += ascii ? 2 : type_size(t);
    }
  }
  needed += static_cast<long double>(count) * row;
  const auto body = static_cast<long double>(file_size) - static_cast<long double>(end);
  if (needed > body + 16)
    throw FormatError("cannot read mesh " + quoted(path) + ": the PLY header announces at least " +
                      std::to_string(static_cast<long long>(needed)) + " bytes of data but the file " +
                      "holds " + std::to_string(static_cast<long long>(body)) +
                      " (truncated or lying header)");
}

}  // namespace anamorph::mesh_detail
