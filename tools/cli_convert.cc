// mograph convert IN.bvh OUT.bvh [--fps F] [--trim] [--relayout KIND,...]: clean,
// resample and/or re-express a clip in another skeleton layout (core/relayout.h).
#include <algorithm>
#include <cstdint>
#include <fmt/format.h>
#include <memory>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/hygiene.h"
#include "core/relayout.h"
#include "core/time_warp.h"
#include "tools/cli.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

struct ConvertArgs {
  std::string in, out;
  double fps = 0;  // 0 = keep the file's rate
  bool trim = false;
  std::string relayout;  // "" = keep the layout
  uint64_t seed = 1;
  int precision = 0;     // 0 = 6, or 8 with --relayout
  std::string offsets;   // "zero" | "keep"; "" = keep with --relayout, else zero
};

std::string Range(const core::FrameRange& r) { return fmt::format("frames {}-{}", r.begin, r.end - 1); }

void ConvertMain(const ConvertArgs& a) {
  core::Motion m = Unwrap(core::ReadBvhFile(a.in));
  if (a.trim) {
    const core::HygieneReport report = core::AnalyzeClip(m);
    for (const core::HygieneFinding& f : report.findings) Progress(m.name() + ": " + f.description);
    const std::vector<core::FrameRange> pieces = core::CleanRanges(m, report, 2);
    if (pieces.empty()) Fail("convert: " + a.in + ": no clean piece of at least 2 frames is left after trimming");
    const auto longest = std::max_element(pieces.begin(), pieces.end(), [](const auto& x, const auto& y) {
      return x.size() < y.size();
    });
    if (pieces.size() == 1) {
      Progress(fmt::format("trim: kept {} of {}", Range(*longest), m.num_frames()));
    } else {
      std::string others;
      for (const auto& p : pieces)
        if (&p != &*longest) others += (others.empty() ? "" : ", ") + Range(p);
      Progress(fmt::format("trim: the clip splits into {} clean pieces; writing the longest, {} of {} (not written: {})",
                      pieces.size(), Range(*longest), m.num_frames(), others));
    }
    core::Motion piece = m.Slice(longest->begin, longest->end);
    piece.set_name(m.name());
    m = std::move(piece);
  }
  if (a.fps > 0) {
    const double from = m.fps();
    m = Unwrap(core::Resample(m, a.fps));
    Progress(fmt::format("resample: {:.6g} -> {:.6g} fps, {} frames", from, a.fps, m.num_frames()));
  }
  core::BvhWriteOptions write;
  write.precision = a.precision > 0 ? a.precision : a.relayout.empty() ? 6 : 8;
  write.keep_position_offsets = a.offsets.empty() ? !a.relayout.empty() : a.offsets == "keep";
  if (a.relayout.empty()) {
    Check(core::WriteBvhFile(m, a.out, write));
  } else {
    const std::vector<core::RelayoutStep> steps = Unwrap(core::ParseRelayoutSpec(a.relayout));
    core::RelayoutOptions options;
    options.seed = a.seed;
    const core::RelayoutResult r = Unwrap(core::Relayout(m, steps, options));
    Check(core::WriteBvhFile(r.motion, a.out, write));
    // The promise of a relayout is that no world position moves: check it on the file
    // as written, read back by our reader.
    const core::Motion back = Unwrap(core::ReadBvhFile(a.out));
    const double err = Unwrap(core::MaxRelayoutError(m, r, back));
    std::string world;
    if (!r.world_rotation.isIdentity(0)) world += ", world rotated so +Y is +Z";
    if (r.world_scale != 1) world += fmt::format(", lengths x {:.9g}", r.world_scale);
    Progress(fmt::format("relayout {}: {} joints, {} channels{}; re-read world positions within {:.3g} body lengths ({:.3g} units)",
                    core::RelayoutSpecName(steps), back.num_joints(), back.skeleton().num_channels(),
                    world, err / core::MaxFrameExtent(m), err));
  }
  Progress(fmt::format("wrote {} ({} frames at {:.6g} fps, {:.3f} s)", a.out, m.num_frames(), m.fps(), m.duration()));
}

}  // namespace

void AddConvertCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Rewrite a BVH clip: drop bad frames (--trim), change its frame rate (--fps), re-express it in another skeleton "
      "layout (--relayout)");
  auto a = std::make_shared<ConvertArgs>();
  cmd->add_option("IN", a->in, "Input BVH file")->required();
  cmd->add_option("OUT", a->out, "Output BVH file (written atomically)")
      ->required();
  cmd->add_option("--fps", a->fps, "Resample to this frame rate (Hz), keeping the duration")
      ->check(PositiveNumber());
  cmd->add_flag("--trim", a->trim,
                "Remove a synthetic rest-pose frame 0, all-zero and frozen frames, cut at jumps, and write the longest "
                "clean piece");
  cmd->add_option("--relayout", a->relayout,
                  "Re-express the clip in another layout without moving any world joint position, kinds applied in "
                  "order, comma-separated: static-root (a constant ROOT above the root), all-channels (6 channels "
                  "per joint, OFFSET = first frame), bone-x (bones along local X, orientation baked into the "
                  "rotations), z-up (world turned so +Y becomes +Z), scale=F (lengths x F), orders=random (Euler "
                  "orders and channel order per joint), rename (meaningless joint names), standard (the reverse: a cmu/-like layout, Y up, the travel joint as "
                  "ROOT with 6 channels, static joints folded away, OFFSETs from the bones). Applied after --trim "
                  "and --fps; the written file is re-read and checked")
      ->type_name("KIND[,KIND...]");
  cmd->add_option("--seed", a->seed, "Seed of the random choices of bone-x, orders=random and rename")
      ->default_val(1);
  cmd->add_option("--precision", a->precision,
                  "Significant digits of the written numbers (default 6, or 8 with --relayout)")
      ->check(CLI::Range(1, 17));
  cmd->add_option("--offsets", a->offsets,
                  "OFFSET written on axes that have a position channel: zero (what three.js, Blender and mograph all "
                  "read alike; three.js adds OFFSET to position channels) or keep (each joint's own OFFSET, e.g. the "
                  "first frame's position for all-channels). Default: keep with --relayout, whose layouts define "
                  "their OFFSETs, else zero")
      ->check(CLI::IsMember({"zero", "keep"}));
  cmd->callback([a] {
    ConvertMain(*a);
    SetExitCode(0);
  });
}

}  // namespace mg::cli
