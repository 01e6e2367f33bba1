#include "graph/source_frames.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/format.h"

namespace mg::graph {
namespace {

// The piece's source fps (its own clip rate when the source did not record one).
double SourceFps(const MotionDatabase& db, int c) {
  const double fps = db.sources[c].source_fps;
  return fps > 0 ? fps : 1.0 / db.frame_time;
}

// Seconds into the source file of piece c's first frame, and of its last graph frame.
// The resampled piece has round(duration x fps) + 1 frames, so its last frame may lie
// up to half a graph frame past the source's last frame; core::Resample clamps the
// sample there, so that frame plays the source's last frame (source_frames known).
double FirstSourceTime(const MotionDatabase& db, int c) { return db.sources[c].source_first_frame / SourceFps(db, c); }
double LastSourceTime(const MotionDatabase& db, int c) {
  const double t = FirstSourceTime(db, c) + (db.clips[c].num_frames() - 1) * db.frame_time;
  const int n = db.sources[c].source_frames;
  return n > 0 ? std::min(t, (db.sources[c].source_first_frame + n - 1) / SourceFps(db, c)) : t;
}

// Seconds into the source file of the last source frame piece c was cut from (a
// request may name it); LastSourceTime when the piece's source length is not recorded.
double EndSourceTime(const MotionDatabase& db, int c) {
  const int n = db.sources[c].source_frames;
  return n > 0 ? (db.sources[c].source_first_frame + n - 1) / SourceFps(db, c) : LastSourceTime(db, c);
}

// The source times a request may name in piece c, seconds into the source file:
// [FirstSourceTime, EndSourceTime] widened by the rounding of a position to it, half a
// source frame (its last source frame maps to its nearest graph frame, the last). When
// the piece's source length was not recorded (older graph files) its end is only known
// to half a graph frame, so the end is widened by that.
struct SourceSpan {
  double begin = 0, end = 0;  // seconds into the source file
};
SourceSpan AcceptedSourceTimes(const MotionDatabase& db, int c) {
  const double half_source = 0.5 / SourceFps(db, c) + 1e-9;
  const double half_end = db.sources[c].source_frames > 0 ? half_source : 0.5 * db.frame_time + 1e-9;
  return {FirstSourceTime(db, c) - half_source, EndSourceTime(db, c) + half_end};
}

// The source frames (the source file's rate) a request may name in piece c: the
// frames whose times lie in AcceptedSourceTimes. Error messages name these.
std::string AcceptedSourceFrames(const MotionDatabase& db, int c) {
  const SourceSpan s = AcceptedSourceTimes(db, c);
  const double fps = SourceFps(db, c);
  return std::to_string(static_cast<int>(std::ceil(s.begin * fps))) + ".." +
         std::to_string(static_cast<int>(std::floor(s.end * fps)));
}

}  // namespace

std::string SourceClipName(const std::string& piece_name) {
  const size_t hash = piece_name.rfind('#');
  if (hash == std::string::npos || hash + 1 == piece_name.size()) return piece_name;
  for (size_t i = hash + 1; i < piece_name.size(); ++i)
    if (piece_name[i] < '0' || piece_name[i] > '9') return piece_name;
  return piece_name.substr(0, hash);
}

int SourceFrameOf(const MotionDatabase& db, int clip, int frame) {
  // Past the source's last frame only at a piece's last frame (LastSourceTime).
  const double t = std::min(FirstSourceTime(db, clip) + frame * db.frame_time, LastSourceTime(db, clip));
  return static_cast<int>(std::lround(t * SourceFps(db, clip)));
}

std::string DescribeFrames(const MotionDatabase& db, int c) {
  const int n = db.clips[c].num_frames();
  return "0.." + std::to_string(n - 1) + " graph frames at " + core::General(1.0 / db.frame_time) + " fps; source frames " +
         AcceptedSourceFrames(db, c) + " at " + core::General(SourceFps(db, c)) + " fps";
}

Result<GraphFrame> GraphFrameOfSource(const MotionDatabase& db, const std::string& field, const std::string& clip,
                                      const ClipPosition& where) {
  const int named = db.FindClip(clip);
  if (named < 0) return MakeFieldError(ErrorCode::kNotFound, field + ".clip", "unknown clip '" + clip + "'");
  if (where.frame || (!where.source_frame && !where.source_time_s)) return GraphFrame{named, where.frame.value_or(0)};
  // Every piece of the same source file (the named one first: a piece name picks its own file).
  const std::string source = SourceClipName(db.sources[named].name);
  const double fps = SourceFps(db, named);
  std::string key;
  double t = 0;
  if (where.source_frame) {
    key = field + ".source_frame";
    if (*where.source_frame < 0) return MakeFieldError(ErrorCode::kInvalidArgument, key, "expected >= 0, got " + std::to_string(*where.source_frame));
    t = *where.source_frame / fps;
  } else {
    key = field + ".source_time_s";
    t = *where.source_time_s;
    if (!std::isfinite(t) || t < 0) return MakeFieldError(ErrorCode::kInvalidArgument, key, "expected a time >= 0 s, got " + core::General(t));
  }
  // The piece that holds t (AcceptedSourceTimes); none: the nearest one names the frames.
  int best = -1;
  double best_gap = std::numeric_limits<double>::infinity();
  std::string kept;
  for (int c = 0; c < db.num_clips(); ++c) {
    if (SourceClipName(db.sources[c].name) != source) continue;
    const SourceSpan s = AcceptedSourceTimes(db, c);
    kept += (kept.empty() ? "" : ", ") + AcceptedSourceFrames(db, c);
    const double gap = t < s.begin ? s.begin - t : t > s.end ? t - s.end : 0;
    if (gap < best_gap) {
      best_gap = gap;
      best = c;
    }
  }
  const std::string what = (where.source_frame ? std::to_string(*where.source_frame) : core::General(t) + " s") + " of clip '" +
                           source + "'";
  if (best < 0 || best_gap > 0)
    return MakeFieldError(ErrorCode::kInvalidArgument,
                     key, what + " is not in the graph: its pieces keep source frames " + kept + " (" + core::General(fps) +
                         " fps; hygiene trimming drops the rest)");
  const int n = db.clips[best].num_frames();
  const int f = static_cast<int>(std::lround((t - FirstSourceTime(db, best)) / db.frame_time));
  return GraphFrame{best, std::clamp(f, 0, n - 1)};
}

void AddSourceFrames(const MotionDatabase& db, std::vector<SegmentInfo>* segments) {
  for (SegmentInfo& s : *segments) {
    const int c = db.FindClip(s.clip);
    if (c < 0 || s.end <= s.begin) continue;
    s.source_clip = SourceClipName(s.clip);
    s.source_begin = SourceFrameOf(db, c, s.begin);
    s.source_end = SourceFrameOf(db, c, s.end - 1) + 1;
  }
}

}  // namespace mg::graph
