#include "graph/source_frames.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace mg::graph {
namespace {

std::string G(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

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
  return "0.." + std::to_string(n - 1) + " graph frames at " + G(1.0 / db.frame_time) + " fps; source frames " +
         std::to_string(SourceFrameOf(db, c, 0)) + ".." + std::to_string(SourceFrameOf(db, c, n - 1)) + " at " +
         G(SourceFps(db, c)) + " fps";
}

Result<GraphFrame> GraphFrameOfSource(const MotionDatabase& db, const std::string& field, const std::string& clip,
                                      const ClipPosition& where) {
  const int named = db.FindClip(clip);
  if (named < 0) return MakeError(ErrorCode::kNotFound, field + ".clip: unknown clip '" + clip + "'");
  if (where.frame || (!where.source_frame && !where.source_time_s)) return GraphFrame{named, where.frame.value_or(0)};
  // Every piece of the same source file (the named one first: a piece name picks its own file).
  const std::string source = SourceClipName(db.sources[named].name);
  const double fps = SourceFps(db, named);
  std::string key;
  double t = 0;
  if (where.source_frame) {
    key = field + ".source_frame";
    if (*where.source_frame < 0) return MakeError(ErrorCode::kInvalidArgument, key + ": expected >= 0, got " + std::to_string(*where.source_frame));
    t = *where.source_frame / fps;
  } else {
    key = field + ".source_time_s";
    t = *where.source_time_s;
    if (!std::isfinite(t) || t < 0) return MakeError(ErrorCode::kInvalidArgument, key + ": expected a time >= 0 s, got " + G(t));
  }
  // A piece holds source times [FirstSourceTime, EndSourceTime] (its last source frame
  // maps to its nearest graph frame, the last); a position within half a source frame of
  // it (rounding) is in it. When the piece's source length was not recorded (older graph
  // files) its end is only known to half a graph frame.
  const bool lengths_known = db.sources[named].source_frames > 0;
  const double half = 0.5 * (lengths_known ? 1.0 / fps : db.frame_time) + 1e-9;
  int best = -1;
  double best_gap = std::numeric_limits<double>::infinity();
  std::string kept;
  for (int c = 0; c < db.num_clips(); ++c) {
    if (SourceClipName(db.sources[c].name) != source) continue;
    const double a = FirstSourceTime(db, c), b = EndSourceTime(db, c);
    kept += (kept.empty() ? "" : ", ") + std::to_string(SourceFrameOf(db, c, 0)) + ".." +
            std::to_string(static_cast<int>(std::lround(b * SourceFps(db, c))));
    const double gap = t < a ? a - t : t > b ? t - b : 0;
    if (gap < best_gap) {
      best_gap = gap;
      best = c;
    }
  }
  const std::string what = (where.source_frame ? std::to_string(*where.source_frame) : G(t) + " s") + " of clip '" +
                           source + "'";
  if (best < 0 || best_gap > half)
    return MakeError(ErrorCode::kInvalidArgument,
                     key + ": " + what + " is not in the graph: its pieces keep source frames " + kept + " (" + G(fps) +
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
