"""Quickstart: from splat arrays to an edited, rendered, saved project, without the CLI.

    PYTHONPATH=build/python python3 python/examples/quickstart.py [OUT_DIR]

Stands in a gsplat/nerfstudio array dump with the demo bunny's arrays, builds a cloud from them,
pulls the ears apart from the front view, renders three views and saves the project (run as a test).
"""

import sys
from pathlib import Path

import numpy as np

import anamorph as am

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/quickstart")
out.mkdir(parents=True, exist_ok=True)

# 1. A capture as arrays (here the demo bunny's; with gsplat: means, scales, quats, opacities, sh0, shN
#    from your checkpoint's tensors, .cpu().numpy()). Our own captures load with am.load("scene.ply", up="-y").
bun = am.load("demo:50000").splats
cloud = am.SplatCloud(bun.positions, bun.log_scales, bun.rotations, bun.opacity_logits, bun.sh_dc, bun.sh_rest)
am.save(out / "bun.ply", am.Model(splats=cloud))

# 2. A project on it, and one edit authored at the front view: handles in pixels of a 400x400 render
#    (x right, y down); the two at the ear tips move, the others pin the body.
project = am.Project.create(out / "bun.ply", out / "bun.anamorph.json")
front = (0, 10)  # (azimuth, polar) in degrees
am.write_image(out / "front.png", am.render(project.model, front, size=(400, 400)))  # where to click
project.add_layer(front, [
    {"at": (162, 51), "translate": (-40, -30)},
    {"at": (238, 51), "translate": (40, -30)},
    {"at": (200, 285)}, {"at": (168, 349)}, {"at": (232, 349)}, {"at": (200, 210)},
], width=(20, 20), name="ears")

# 3. Three views: the edit holds at the front and fades as the camera turns.
for azimuth in (0, 30, 90):
    image = am.render(project, (azimuth, 10), size=(400, 400))  # (400, 400, 4) uint8
    am.write_image(out / f"view_{azimuth}.png", image)
print("layer weights at 0/30/90 degrees:", [round(float(project.field.weights((a, 10))[0]), 3) for a in (0, 30, 90)])

# 4. The field itself on arrays: deformed centres and their 3x3 Jacobians at the front view.
positions, jacobians = project.field.evaluate(cloud.positions, front)
print(f"largest displacement {np.linalg.norm(positions - cloud.positions, axis=1).max():.3f} world units")

project.save()
print(f"wrote {project.path} and the views in {out}/")
