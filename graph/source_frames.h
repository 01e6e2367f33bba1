// Source frames and graph frames. A graph's clips are the source files' clean
// pieces (hygiene trimming may drop a T-pose frame at the start, or cut a clip in
// two: pieces "07_12", "07_12#2", ...) resampled to the graph's working rate, so
// frame 300 of a 120 fps source file is not frame 300 of the graph's clip (at
// 30 fps it is about frame 75, less what was trimmed). GET /v1/clips/{id} and
// `mograph info` report source frames; requests may name either:
//   "frame"          a graph frame of the named piece (the working rate, after trimming);
//   "source_frame"   a frame of the source file, at the source file's own rate;
//   "source_time_s"  seconds into the source file (source frame / source fps).
// A source position maps to the piece that holds it and the nearest graph frame
// of that piece; responses report both (segments' source_begin / source_end).
//
// Units: frames are indices; times are seconds from the source file's first frame.
#pragma once

#include <optional>
#include <string>

#include "core/result.h"
#include "graph/motion_database.h"
#include "graph/synthesis_request.h"

namespace mg::graph {

// Where in a clip: exactly one of frame, source_frame, source_time_s is set (a
// front end's parser enforces it; none set means the caller's default).
struct ClipPosition {
  std::optional<int> frame;            // graph frame of the named piece
  std::optional<int> source_frame;     // source file frame (its own fps)
  std::optional<double> source_time_s; // seconds into the source file
};

struct GraphFrame {
  int clip = -1;   // database clip (piece) index
  int frame = 0;   // frame of that piece, working rate
};

// The source name of a piece: "07_12#2" -> "07_12"; other names unchanged.
std::string SourceClipName(const std::string& piece_name);

// Resolves a source position of clip `clip` (a source clip name, or a piece
// name) to the piece holding it and the nearest graph frame. Errors name `field`
// (e.g. "start", "constraints.poses[0]"): kNotFound for an unknown clip,
// kInvalidArgument for a position outside the source file or in a part the graph
// does not keep ("constraints.poses[0].source_frame: 2 of clip '07_01' was
// trimmed from the graph: its pieces keep source frames 1..316 (120 fps)").
Result<GraphFrame> GraphFrameOfSource(const MotionDatabase& db, const std::string& field, const std::string& clip,
                                      const ClipPosition& where);

// The source frame (at the source file's rate, rounded) that graph frame `frame`
// of piece `clip` plays. A piece's last graph frame may lie up to half a graph frame
// past the source's last frame (the resampled length is rounded to whole graph
// frames); it then plays the source's last frame, which is what this returns. Graph
// files saved before pieces recorded their source length (ClipSource::source_frames
// == 0) give the unclamped estimate there: up to 2 source frames past the end for
// 120 fps clips in a 30 fps graph.
int SourceFrameOf(const MotionDatabase& db, int clip, int frame);

// "0..79 graph frames at 30 fps; source frames 1..316 at 120 fps": the two
// numberings of a piece, for error messages. The source frames are the ones a request
// may name (GraphFrameOfSource accepts exactly these): up to the source's last frame
// even when the piece's last graph frame plays an earlier one (its resampled length
// rounded down).
std::string DescribeFrames(const MotionDatabase& db, int clip);

// Fills the segments' source_clip / source_begin / source_end from their clip
// (piece name) and graph frames.
void AddSourceFrames(const MotionDatabase& db, std::vector<SegmentInfo>* segments);

}  // namespace mg::graph
