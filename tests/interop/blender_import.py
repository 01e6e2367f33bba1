# Imports a BVH file with Blender's own importer and dumps what Blender shows, per frame,
# as JSON. Run headless:
#   blender -b --factory-startup --python tests/interop/blender_import.py -- IN.bvh OUT.json
# or, for many files in one Blender process (Blender's start-up costs seconds; each import
# gets an empty scene: the previous file's objects, armatures and actions are removed):
#   blender -b --factory-startup --python tests/interop/blender_import.py -- --batch LIST
# LIST: one "IN.bvh<TAB>OUT.json" per line. In batch mode the positions go to OUT.json's
# side file OUT.json.f32 (raw little-endian float32, Blender's own precision: the heads of
# every frame, then the tails of every frame, each frame bones x 3) and OUT.json names it
# ("positions_file") instead of holding "heads" / "tails".
#
# Import settings: the operator's defaults (bpy.ops.import_anim.bvh(filepath=...)) except
# update_scene_fps / update_scene_duration, which only set the scene's frame rate and end
# frame from the file (so the frame time Blender read can be reported) and do not touch the
# armature or its animation. The defaults that matter:
#   axis_forward='-Z', axis_up='Y': the file is taken as Y-up, -Z-forward and turned into
#     Blender's Z-up, -Y-forward world, i.e. a file point (x, y, z) appears at Blender
#     (x, -z, y). The rotation is baked into the armature (transform_apply), so the armature
#     object's matrix_world is the identity afterwards.
#   global_scale=1: Blender units = file units (no cm -> m conversion).
#   rotate_mode='NATIVE': each pose bone keeps its joint's Euler order. (The importer
#     re-expresses each key in the bone's rest frame and converts it back to Euler in
#     single precision; near that Euler's gimbal lock this loses up to ~1e-3 rad. For
#     measuring that, $MOGRAPH_BLENDER_ROTATE_MODE=QUATERNION imports quaternion keys
#     instead; the dump records the mode.)
#   frame_start=1, use_fps_scale=False: BVH frame f (0-based) is Blender frame 1 + f, one
#     Blender frame per BVH frame whatever the scene's frame rate.
#
# Output (world = Blender's world frame, Blender units):
#   {"tool": "blender", "version": "3.4.1",
#    "frame_time": scene fps_base / fps (seconds),
#    "frames": number of keys on the action's curves (= frames imported),
#    "frame_range": [first, last] Blender frame of the action,
#    "axis_forward": ..., "axis_up": ..., "global_scale": ...,
#    "bones": [{"name": ..., "parent": name or null}, ...] (file order),
#    "heads": [[x, y, z, ...3 per bone], ...one list per frame],
#    "tails": [[...], ...] same layout (a bone's tail is its End Site when it has one)}
import json
import os
import sys
from array import array

import bpy


def patch_universal_newline_mode():
    """Debian bookworm's Blender 3.4.1 runs on the system Python 3.11, where open(..., 'rU')
    (used by io_anim_bvh.import_bvh.read_bvh) raises "ValueError: invalid mode: 'rU'": the
    importer cannot read any file. Give that module an open() without the 'U' flag (text
    mode reads CR, LF and CRLF alike anyway); nothing else of the importer changes."""
    import builtins
    import io_anim_bvh.import_bvh as importer

    def open_without_u(file, mode='r', *args, **kwargs):
        return builtins.open(file, mode.replace('U', ''), *args, **kwargs)

    try:
        builtins.open(__file__, 'rU').close()
    except ValueError:
        importer.open = open_without_u
        return True
    return False


def rotate_mode():
    mode = os.environ.get("MOGRAPH_BLENDER_ROTATE_MODE", "NATIVE")
    if mode not in ("NATIVE", "QUATERNION"):
        raise SystemExit("blender: MOGRAPH_BLENDER_ROTATE_MODE=%s: expected NATIVE or QUATERNION" % mode)
    return mode


def import_and_dump(bvh_path, out_path, binary):
    # Defaults of the operator (stated explicitly so a changed default shows up here).
    op_args = dict(filepath=bvh_path, axis_forward='-Z', axis_up='Y', global_scale=1.0,
                   rotate_mode=rotate_mode(), frame_start=1, use_fps_scale=False,
                   update_scene_fps=True, update_scene_duration=True)
    result = bpy.ops.import_anim.bvh(**op_args)
    if result != {'FINISHED'}:
        raise SystemExit("blender: import of %s returned %s" % (bvh_path, result))

    scene = bpy.context.scene
    arm = next(o for o in scene.objects if o.type == 'ARMATURE')
    action = arm.animation_data.action if arm.animation_data else None
    key_counts = sorted({len(c.keyframe_points) for c in action.fcurves}) if action else [0]
    if len(key_counts) != 1:
        raise SystemExit("blender: curves have different key counts %s" % key_counts)
    num_frames = key_counts[0]
    frame_range = list(action.frame_range) if action else [1, 1]

    # The importer creates the bones in file order; arm.data.bones keeps that order.
    bones = list(arm.data.bones)
    pose_bones = [arm.pose.bones[b.name] for b in bones]
    mw = arm.matrix_world.copy()

    out = {
        "tool": "blender",
        "version": bpy.app.version_string,
        "frame_time": scene.render.fps_base / scene.render.fps,
        "frames": num_frames,
        "frame_range": frame_range,
        "axis_forward": op_args["axis_forward"],
        "axis_up": op_args["axis_up"],
        "global_scale": op_args["global_scale"],
        "rotate_mode": op_args["rotate_mode"],
        "patched_open_mode_rU": PATCHED,
        "matrix_world": [list(r) for r in mw],
        "bones": [{"name": b.name, "parent": b.parent.name if b.parent else None} for b in bones],
    }
    if binary:
        # Pose bone heads and tails (armature space) after frame_set: Blender's own
        # evaluation, read in bulk. The importer bakes its axis change into the armature,
        # so armature space is world space; anything else is refused rather than guessed.
        if any(abs(mw[r][c] - (1.0 if r == c else 0.0)) > 0 for r in range(4) for c in range(4)):
            raise SystemExit("blender: %s: armature matrix_world is not the identity" % bvh_path)
        ordered = [pb.name for pb in arm.pose.bones] == [pb.name for pb in pose_bones]
        if not ordered:
            raise SystemExit("blender: %s: pose bones are not in file order" % bvh_path)
        buf = array('f', [0.0]) * (3 * len(pose_bones))
        heads, tails = array('f'), array('f')
        for f in range(num_frames):
            scene.frame_set(1 + f)
            arm.pose.bones.foreach_get('head', buf)
            heads.extend(buf)
            arm.pose.bones.foreach_get('tail', buf)
            tails.extend(buf)
        if sys.byteorder != 'little':
            heads.byteswap()
            tails.byteswap()
        with open(out_path + ".f32", "wb") as fh:
            heads.tofile(fh)
            tails.tofile(fh)
        out["positions_file"] = out_path + ".f32"
        out["positions_layout"] = "float32 heads[frames][bones][3] then tails[frames][bones][3]"
    else:
        heads, tails = [], []
        for f in range(num_frames):
            scene.frame_set(1 + f)
            h, t = [], []
            for pb in pose_bones:
                h.extend(mw @ pb.head)
                t.extend(mw @ pb.tail)
            heads.append(h)
            tails.append(t)
        out["heads"] = heads
        out["tails"] = tails
    with open(out_path, "w") as fh:
        json.dump(out, fh)


def clear_scene():
    """Removes what an import made, so the next file is evaluated alone."""
    for o in list(bpy.data.objects):
        bpy.data.objects.remove(o)
    for a in list(bpy.data.actions):
        bpy.data.actions.remove(a)
    for a in list(bpy.data.armatures):
        bpy.data.armatures.remove(a)


PATCHED = False


def main(argv):
    global PATCHED
    usage = ("usage: blender -b --factory-startup --python blender_import.py -- IN.bvh OUT.json\n"
             "       blender -b --factory-startup --python blender_import.py -- --batch LIST")
    if len(argv) != 2:
        raise SystemExit(usage)
    PATCHED = patch_universal_newline_mode()
    if argv[0] != "--batch":
        import_and_dump(argv[0], argv[1], binary=False)
        return
    with open(argv[1]) as fh:
        pairs = [line.rstrip("\n").split("\t") for line in fh if line.strip()]
    for pair in pairs:
        if len(pair) != 2:
            raise SystemExit("blender: %s: expected IN<TAB>OUT per line, got %r" % (argv[1], pair))
    for bvh_path, out_path in pairs:
        clear_scene()
        import_and_dump(bvh_path, out_path, binary=True)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])
