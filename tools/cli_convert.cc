// mograph convert IN.bvh OUT.bvh [--fps F] [--trim]: clean and/or resample a clip.
#include <algorithm>
#include <memory>

#include "core/bvh_reader.h"
#include "core/bvh_writer.h"
#include "core/hygiene.h"
#include "core/time_warp.h"
#include "tools/cli.h"
#include "tools/cli_util.h"

namespace mg::cli {
namespace {

struct ConvertArgs {
  std::string in, out;
  double fps = 0;  // 0 = keep the file's rate
  bool trim = false;
};

std::string Range(const core::FrameRange& r) { return Printf("frames %d-%d", r.begin, r.end - 1); }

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
      Progress(Printf("trim: kept %s of %d", Range(*longest).c_str(), m.num_frames()));
    } else {
      std::string others;
      for (const auto& p : pieces)
        if (&p != &*longest) others += (others.empty() ? "" : ", ") + Range(p);
      Progress(Printf("trim: the clip splits into %zu clean pieces; writing the longest, %s of %d (not written: %s)",
                      pieces.size(), Range(*longest).c_str(), m.num_frames(), others.c_str()));
    }
    core::Motion piece = m.Slice(longest->begin, longest->end);
    piece.set_name(m.name());
    m = std::move(piece);
  }
  if (a.fps > 0) {
    const double from = m.fps();
    m = Unwrap(core::Resample(m, a.fps));
    Progress(Printf("resample: %.6g -> %.6g fps, %d frames", from, a.fps, m.num_frames()));
  }
  Check(core::WriteBvhFile(m, a.out));
  Progress(Printf("wrote %s (%d frames at %.6g fps, %.3f s)", a.out.c_str(), m.num_frames(), m.fps(), m.duration()));
}

}  // namespace

void AddConvertCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("convert", "Rewrite a BVH clip: drop bad frames (--trim) and/or change its frame rate (--fps)");
  auto a = std::make_shared<ConvertArgs>();
  cmd->add_option("IN", a->in, "Input BVH file")->required();
  cmd->add_option("OUT", a->out, "Output BVH file (written atomically)")
      ->required();
  cmd->add_option("--fps", a->fps, "Resample to this frame rate (Hz), keeping the duration")
      ->check(PositiveNumber());
  cmd->add_flag("--trim", a->trim,
                "Remove a synthetic rest-pose frame 0, all-zero and frozen frames, cut at jumps, and write the longest "
                "clean piece");
  cmd->callback([a] {
    ConvertMain(*a);
    SetExitCode(0);
  });
}

}  // namespace mg::cli
