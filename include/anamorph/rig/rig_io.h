// Rig files: a rig as JSON (nlohmann), written with full double precision so that loading gives back
// bit-identical values.
//
// Schema (version 1), all positions in px, angles in RADIANS:
//   {"format": "anamorph-rig", "version": 1,
//    "view": {"azimuth": θ, "polar": η},
//    "camera": {"target": [x,y,z], "radius": r, "fov_y": rad, "width": W, "height": H},
//    "model": "path or empty",                  (optional, the model the rig was made from)
//    "mesh_options": {"min_angle_deg":…, "max_area_px2":…, "skirt_margin_px":…, "max_vertices":…},
//    "silhouette": {"outlines": [{"hole": false, "points": [x0,y0,x1,y1,…]}], "hole_seeds": [x,y,…],
//                   "region": {"kind": "polygon" | "mask" | "pick", "pick": [x,y] (kind pick only),
//                              "outlines": [{"hole": false, "points": [x0,y0,…]}]}},   (optional: only
//                   written for a rig cut to a region, anamorph/rig/region.h; files without it load as
//                   before)
//    "mesh": {"vertices": [x,y,…], "triangles": [a,b,c,…], "skirt_points": [x,y,…],
//             "skirt_triangles": [a,b,c,…], "skirt_box": [x0,y0,x1,y1]},
//    "handles": [{"rest": [x,y], "vertex": v, "translation": [dx,dy], "rotation": rad}],
//    "weights": [w_00, w_01, …]}                (#V × #H, row-major)
#pragma once

#include <filesystem>
#include <string>

#include "anamorph/rig/rig.h"

namespace anamorph {

// Serialises to a JSON string / parses one. `what` names the source in error messages. Parsing throws
// FormatError for malformed JSON, a wrong format tag or version, missing fields, wrong sizes, NaN or
// infinite values, indices out of range.
std::string rig_to_json(const Rig& rig, const std::string& model_path = "");
Rig rig_from_json(const std::string& text, const std::string& what = "rig",
                  std::string* model_path = nullptr);

// Files (written atomically through a temporary file). IoError when a file cannot be read or written.
void save_rig(const std::filesystem::path& path, const Rig& rig, const std::string& model_path = "");
Rig load_rig(const std::filesystem::path& path, std::string* model_path = nullptr);

}  // namespace anamorph
