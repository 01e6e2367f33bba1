#include "graph/path_matching.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace mg::graph {

namespace {

// The polyline cut into M pieces [j h, (j + 1) h), each as straight sub-segments
// [a, b] (arc lengths arc_a..arc_b): one, or more where a corner falls inside the piece.
class PathPieces {
 public:
  PathPieces(const Polyline& line, int M, double h) : first_sub_(M + 1, 0) {
    const double L = line.length();
    const std::vector<double>& arc = line.arc_lengths();
    const int num_points = static_cast<int>(line.points().size());
    int cursor = 0;
    for (int j = 0, seg = 0; j < M; ++j) {
      first_sub_[j] = static_cast<int>(subs_.size());
      const double lo = j * h, hi = j + 1 == M ? L : (j + 1) * h;
      while (seg + 2 < num_points && arc[seg + 1] <= lo) ++seg;
      for (int i = seg; i + 1 < num_points && arc[i] < hi; ++i) {
        const double arc_a = std::max(lo, arc[i]), arc_b = std::min(hi, arc[i + 1]);
        if (arc_b < arc_a) continue;
        subs_.push_back(MakeSub(line.At(arc_a, &cursor), line.At(arc_b, &cursor), arc_a, arc_b));
      }
      if (static_cast<int>(subs_.size()) == first_sub_[j]) {
        const Eigen::Vector2d q = line.At(lo, &cursor);
        subs_.push_back(MakeSub(q, q, lo, lo));
      }
    }
    first_sub_[M] = static_cast<int>(subs_.size());
  }

  struct Near {
    double d2 = std::numeric_limits<double>::infinity();  // squared distance, file units^2
    double arc = 0;                                        // arc length of the point
    Eigen::Vector2d point{0, 0};
  };
  // Nearest point of piece j to x.
  Near Nearest(const Eigen::Vector2d& x, int j) const {
    Near best;
    for (int k = first_sub_[j]; k < first_sub_[j + 1]; ++k) {
      const Sub& u = subs_[k];
      const double t = u.len2 > 0 ? std::clamp((x - u.a).dot(u.ab) / u.len2, 0.0, 1.0) : 0.0;
      const Eigen::Vector2d p = u.a + t * u.ab;
      const double d = (x - p).squaredNorm();
      if (d < best.d2) {
        best.d2 = d;
        best.arc = u.arc_a + t * (u.arc_b - u.arc_a);
        best.point = p;
      }
    }
    return best;
  }
  double Distance(const Eigen::Vector2d& x, int j) const { return std::sqrt(Nearest(x, j).d2); }

 private:
  struct Sub {
    Eigen::Vector2d a, ab;  // start, and end - start (file units)
    double len2;            // |ab|^2
    double arc_a, arc_b;
  };
  static Sub MakeSub(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double arc_a, double arc_b) {
    const Eigen::Vector2d ab = b - a;
    return {a, ab, ab.squaredNorm(), arc_a, arc_b};
  }
  std::vector<Sub> subs_;
  std::vector<int> first_sub_;
};

// The tracked projection: the piece of each frame minimising the summed distances
// with pieces never going back along the path.
// D(f, j) = d(x_f, piece j) + min_{j' <= j} D(f - 1, j'); back[f][j] = that j'.
std::vector<int> TrackPieces(const std::vector<Eigen::Vector2d>& positions, const PathPieces& pieces, int M) {
  const int F = static_cast<int>(positions.size());
  std::vector<double> D(M), prev(M);
  std::vector<uint16_t> back(static_cast<size_t>(F) * M);
  for (int j = 0; j < M; ++j) D[j] = pieces.Distance(positions[0], j);
  for (int f = 1; f < F; ++f) {
    prev.swap(D);
    double run = std::numeric_limits<double>::infinity();
    int arg = 0;
    uint16_t* bk = &back[static_cast<size_t>(f) * M];
    for (int j = 0; j < M; ++j) {
      if (prev[j] < run) {
        run = prev[j];
        arg = j;
      }
      bk[j] = static_cast<uint16_t>(arg);
      D[j] = run + pieces.Distance(positions[f], j);
    }
  }
  int j = static_cast<int>(std::min_element(D.begin(), D.end()) - D.begin());
  std::vector<int> piece(F);
  for (int f = F - 1; f >= 0; --f) {
    piece[f] = j;
    if (f > 0) j = back[static_cast<size_t>(f) * M + j];
  }
  return piece;
}

}  // namespace

PathMatch MatchPathMonotone(const std::vector<Eigen::Vector2d>& positions, const Polyline& line, double body_length) {
  PathMatch out;
  if (positions.empty() || !line.valid()) return out;
  const double L = line.length();
  const double bl = body_length > 0 ? body_length : 1.0;
  // Pieces [j h, (j + 1) h) of the polyline; h >= kPieceBl body lengths, and at
  // most ~kMaxCells frame x piece cells (the back-pointers are 2 bytes each).
  constexpr double kPieceBl = 0.05;
  constexpr double kMaxCells = 8e6;
  const int F = static_cast<int>(positions.size());
  const double max_pieces = std::clamp(kMaxCells / F, 16.0, 65535.0);
  const int M = std::max(1, static_cast<int>(std::ceil(std::min(L / (kPieceBl * bl), max_pieces))));
  const double h = L / M;
  const PathPieces pieces(line, M, h);
  const std::vector<int> piece = TrackPieces(positions, pieces, M);
  out.point.resize(F);
  out.arc.resize(F);
  out.distance.resize(F);
  for (int f = 0; f < F; ++f) {
    const PathPieces::Near n = pieces.Nearest(positions[f], piece[f]);
    out.point[f] = n.point;
    out.arc[f] = n.arc;
    out.distance[f] = std::sqrt(n.d2);
  }
  return out;
}

}  // namespace mg::graph
