// Studio session scripts (`anamorph-studio --script session.txt`): one command per line, run one per
// frame through the same code paths as the UI, so that a test can drive the real window.
//
// Syntax: words separated by blanks; '#' starts a comment; blank lines are skipped. Commands
// (angles in degrees, pixel positions in the layer's image, px):
//   open MODEL|PROJECT            open demo / demo-mesh / a file (as the Open dialog does)
//   view AZ POLAR                 set the free orbit view
//   layer-view                    move the free view to the selected layer's view
//   new-layer [NAME]              "new layer here" at the free view (waits for the rig to be built)
//   select-layer I                select layer I (0-based)
//   add-handle X Y                click in the layer pane at (X, Y) (waits for the re-mesh)
//   drag-handle I DX DY [ROT]     drag handle I by (DX, DY) px, optionally rotate by ROT degrees
//   remove-handle I
//   width AZ_DEG POLAR_DEG        the selected layer's falloff widths
//   depth NEAR FAR | depth off    the selected layer's depth range
//   enable I | disable I | delete-layer I | duplicate-layer I | move-layer FROM TO | rename I NAME
//   up +y|-y|+z                  the model's up axis (Model > Up axis; only before the first layer)
//   undo | redo
//   maximize PANE | restore       PANE: pane1..pane4
//   screenshot PANE|window FILE   pane1..pane4: the pane's render at its render size (pane1 with the
//                                 rig overlay); window: the whole window as shown
//   save FILE                     save the project
//   reference FILE [OPACITY] | reference off    a reference image over panes 1 and 2 (default 0.5)
//   bake FILE                     write the model as deformed for the free view (waits for it)
//   turntable PATH FRAMES         export a turntable around the free view (.mp4/.gif/folder/), waits
//   time-frames N                 drag handle 0 and orbit the free view 1 px / 1° per frame for N
//                                 frames, then print the mean frame time
//   expect-layers N | expect-handles N     fail (exit code 2) when the count differs
//   field auto|cpu|gpu            where the panes evaluate the field (View > Field)
//   expect-uploads N              fail (exit code 2) unless the model went to the GPU N times since it
//                                 was opened (its preview counts too; panes share one upload)
//   lasso X,Y X,Y X,Y ...         pane 1's lasso: restrict the selected layer to this polygon (layer px)
//   pick X Y                      pane 1's "pick part": restrict it to the part under (X, Y) (GrabCut:
//                                 its depth span becomes the layer's depth range; see select)
//   select grabcut|connected [DEPTH]   how "pick part" selects (pane 1's "GrabCut" box), DEPTH its
//                                 depth threshold in world units (0: automatic)
//   mirror-handle I [auto | X,Y X,Y]   Layer > Mirror handle: handle I gets a partner across the
//                                 mirror line (two points, layer px; auto, the default: the model's
//                                 symmetry plane projected into the layer's image); they move mirrored
//   mirror-layer I [PLANE]        Layer > Mirror layer: add layer I's mirror image through PLANE
//                                 (auto, the default, x, y, z or NX,NY,NZ,D)
//   add-turn-layer [G [MIN MAX]]  "Turn toward camera": a turn layer of the selected layer's region, gain G
//                                 (degrees per degree of azimuth), azimuth limits MIN..MAX degrees
//   expect-turn N                 fail (exit code 2) unless layer N (from 1) is a turn layer
//   clear-region                  pane 1's "clear region"
//   add-bone X0 Y0 X1 Y1 [PARENT] pane 1's bone tool: a bone from (X0, Y0) to (X1, Y1), layer px at rest,
//                                 PARENT an earlier bone's index (waits for the re-mesh)
//   add-cage X,Y X,Y X,Y ...      pane 1's cage tool: a cage through these corners (waits)
//   add-cut X,Y X,Y ...           pane 1's cut tool: a cut along this polyline (waits)
//   drag-bone-tip I X Y           drag bone I's tip to (X, Y) layer px: the bone turns to point there
//   expect-shapes B C K           fail (exit code 2) unless the selected layer has B bones, C cages and
//                                 K cuts (cage corners are handles: expect-handles counts them)
//   expect-region none|polygon|pick|mask   fail (exit code 2) unless the selected layer's region is so
//   double-click PANE X Y         "frame this": orbit the free view about the point shown at (X, Y),
//                                 image px of pane2..pane4 at its full size (nothing there: no change)
//   frame-region | frame-all      View > Frame region (F) / Frame all (Home)
//   zoom F                        the free view's radius, F × the default framing's (the mouse wheel)
//   expect-target X Y Z TOL       fail (exit code 2) unless the free view's orbit target is within TOL
//   expect-weight I W TOL         fail (exit code 2) unless layer I's B_k at the free camera (its
//                                 direction about the layer's target) is within TOL of W
//   browse open|save-as|bake|export|reference [N]   open that file dialog (File > Open, Save as,
//                                 Bake, Export turntable, View > Reference image) in the folder it was
//                                 last left in, else the project's, else the current one; N: export's
//                                 frames, reference's opacity
//   browse-cd DIR                 the dialog's path field: go to DIR (relative to the folder shown,
//                                 "..", "~/…" or absolute); a folder that cannot be read fails the line
//   browse-pick NAME              as a double-click on NAME in the list (save dialogs: NAME typed in the
//                                 file name field, then Save): a folder is entered, a file taken; an
//                                 error (no such file, a foreign format) fails the line
//   browse-here                   export's "frames into this folder"
//   browse-confirm yes|no         answer the dialog's "replace it?" question
//   browse-filter I               the dialog's format filter I (0: the dialog's default, last: all files)
//   browse-hidden on|off          show hidden entries
//   browse-cancel                 close the dialog without an answer
//   expect-browse [ENTRY ...]     fail (exit code 2) unless the dialog lists exactly these entries, in
//                                 this order (folders with a trailing '/'); none: an empty folder
//   shot-key [T]                  the Shot panel's "key the free camera" at T s (default: the shot time)
//   shot-time T                   scrub to T s: panes 3 and 4 fly to the shot's camera there
//   shot-move I T | shot-delete I move key I to T s / delete it
//   shot-play | shot-pause        play (one shot frame per UI frame in a script) / pause
//   shot-interpolation smooth|linear|step
//   shot-load FILE                load a camera path (any format read_camera_path reads) as the shot
//   shot-save FILE | shot-save-nerfstudio FILE    save the shot as our keyframe file / camera_path.json
//   expect-keys N                 fail (exit code 2) unless the shot has N keys
//   expect-shot-camera I TOL      fail (exit code 2) unless panes 3 and 4 show the shot and pane 3's
//                                 camera is key I's (eye distance, rotation entries, relative focal
//                                 length all within TOL)
//   clip NAME|rest                the Timeline panel's clip (a skinned character; rest: the rest pose)
//   time T                        the timeline's time, seconds (clamped to the clip)
//   fps F                         the timeline's frame rate (a scripted play advances 1/F s per frame)
//   play | pause                  timeline playback (one frame per UI frame in a script)
//   loop on|off                   playing past the clip's end wraps (on) or stops there (off)
//   anchor JOINT|root             the selected layer's anchor joint (the layer panel's dropdown; undoable)
//   expect-time T TOL             fail (exit code 2) unless the timeline's time is within TOL of T
//   expect-anchor JOINT|root      fail (exit code 2) unless the selected layer's anchor is JOINT
//   expect-layer-pose CLIP|rest T fail (exit code 2) unless the selected layer was authored at T s of CLIP
//   expect-anchor-view AZ POLAR TOL   fail (exit code 2) unless the free camera, as the selected layer's
//                                 anchor sees it (the view sphere's ring; degrees), is within TOL degrees
//   wait N                        idle for N frames
//   quit
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace anamorph::studio {

struct ScriptCommand {
  int line = 0;                           // 1-based line in the script
  std::string name;                       // e.g. "drag-handle"
  std::vector<std::string> args;          // the words after the name
  double number(size_t i) const;          // args[i] as a finite number; throws FormatError naming the line
  int integer(size_t i) const;            // args[i] as an integer ≥ 0; throws FormatError naming the line
  Eigen::Vector2d point(size_t i) const;  // args[i] "X,Y" as a finite point; throws FormatError
};

// Parses and checks names and argument counts; throws FormatError naming `what`, the line and the
// problem (unknown command, wrong number of arguments, a non-numeric number).
std::vector<ScriptCommand> parse_script(const std::string& text, const std::string& what = "script");
std::vector<ScriptCommand> load_script(const std::string& path);  // IoError when unreadable

}  // namespace anamorph::studio
