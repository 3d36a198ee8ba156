#!/usr/bin/env bash
# Regenerate the pictures of README.md and docs/ from the examples' outputs: every picture is
# drawn by the project's own `artbody render` (the candidate table by `artbody bind
# --report-picture`), on the stages the examples and the demo write.
#
#     docs/images/regenerate.sh            # needs the render extra and Debian's inventor-data
#
# Works in a temporary folder; only the PNGs below are written into docs/images/.
set -euo pipefail

IMAGES=$(cd "$(dirname "$0")" && pwd)
REPO=$(cd "$IMAGES/../.." && pwd)
MODELS=/usr/share/inventor/data/models
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"

# The demo (built-in mannequin, human20, walk): README's first picture, binding.md's table.
artbody demo -o demo --no-pictures
artbody render demo/demo.usda --time 0 --view three-quarter -o "$IMAGES/demo.png"
artbody bind demo/mannequin.usda --skeleton human20 -o table.usda \
    --report-picture "$IMAGES/candidate_table.png"

# robotcop.iv: its facesets as imported, bound at rest (binding.md), and keyed (gallery).
artbody import "$MODELS/robots/robotcop.iv" -o robotcop_geom.usda --up-axis Z \
    --meters-per-unit 0.001
artbody render robotcop_geom.usda --color-by faceset --view three-quarter \
    -o "$IMAGES/robotcop_facesets.png"
artbody bind "$MODELS/robots/robotcop.iv" --no-calibrate -o robotcop_bound.usda \
    --skeleton "$REPO/examples/robotcop/robotcop_skeleton.json"
artbody render robotcop_bound.usda --view three-quarter -o "$IMAGES/robotcop_bound_34.png"
python "$REPO/examples/robotcop/robotcop.py" robotcop
artbody render robotcop/robotcop.usda --time 6 --view three-quarter --size 480 \
    -o "$IMAGES/robotcop_animated.png"

# legoDog.iv on its quadruped skeleton, in its trot (examples/legodog).
python "$REPO/examples/legodog/legodog.py" legodog
artbody render legodog/legodog.usda --time 4 --view three-quarter --size 480 \
    -o "$IMAGES/legodog_trot.png"

# cubeMan.iv: the skeleton from its own hierarchy, the left hand placed by IK.
python "$REPO/examples/cubeman/cubeman.py" cubeman
artbody render cubeman/cubeman.usda --view three-quarter --size 480 -o "$IMAGES/cubeman_ik.png"

# CesiumMan.glb: its artist skin stripped, re-bound to its own skeleton.
python "$REPO/examples/cesiumman/rebind.py" cesiumman
artbody render cesiumman/cesiumman.usda --view three-quarter --size 480 \
    -o "$IMAGES/cesiumman_bound.png"

# The guide's experiment: the left hand's IK reach at frame 84, after the walk clip.
artbody export-bvh demo/demo.usda -o walk.bvh
artbody bind demo/mannequin.usda --skeleton human20 -o reach.usda
artbody motion reach.usda walk.bvh --in-place
artbody key reach.usda l_knee 0 --time 84 --in-place
artbody ik reach.usda --effector l_wrist --target 35 155 195 --root l_shoulder --time 84 --key \
    --in-place
artbody render reach.usda --time 84 --view three-quarter --size 480 -o "$IMAGES/guide_reach.png"

# The demo's physics export dropped as a ragdoll in MuJoCo (its own venv), three time codes.
python "$REPO/examples/ragdoll/ragdoll.py" demo
for t in 0 20 48; do
  artbody render demo/demo_ragdoll.usda --time "$t" --view three-quarter --size 320 -o "r$t.png"
done
python - "$IMAGES/ragdoll.png" <<'PY'
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as im
import matplotlib.pyplot as plt

fig, axes = plt.subplots(1, 3, figsize=(9.6, 3.4), dpi=100)
for ax, t in zip(axes, (0, 20, 48)):
    ax.imshow(im.imread(f"r{t}.png"))
    ax.set_axis_off()
    ax.set_title(f"time code {t}", fontsize=9)
plt.tight_layout()
plt.savefig(sys.argv[1])
PY

# The browser editor before and after its end-to-end edits (headless chromium, Playwright):
# the test writes "$IMAGES/editor_before.png" and "$IMAGES/editor_after.png".
ARTBODY_EDITOR_SHOTS="$IMAGES" python -m pytest -q -p no:cacheprovider \
    "$REPO/tests/test_editor_browser.py::test_edit_in_the_page_saves_what_artbody_run_writes"

ls -l "$IMAGES"/*.png
