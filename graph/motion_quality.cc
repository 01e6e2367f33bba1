#include "graph/motion_quality.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include "core/foot_contact.h"
#include "core/kinematics.h"
#include "graph/polyline.h"

namespace mg::graph {
namespace {

// Quantile q in [0, 1] of the values (linear interpolation between order
// statistics); 0 for an empty set. Reorders `v`.
double Quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  const double t = pos - static_cast<double>(lo);
  return v[lo] * (1 - t) + v[hi] * t;
}

// The q-quantile order statistic (no interpolation), as core::DetectContacts takes
// its per-point floor.
double LowQuantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

namespace {

// The polyline cut into M pieces [j h, (j + 1) h), each as straight sub-segments
// [a, b] (arc la..lb): one, or more where a corner falls inside the piece.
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
        const double la = std::max(lo, arc[i]), lb = std::min(hi, arc[i + 1]);
        if (lb < la) continue;
        subs_.push_back({line.At(la, &cursor), line.At(lb, &cursor), la, lb});
      }
      if (static_cast<int>(subs_.size()) == first_sub_[j]) {
        const Eigen::Vector2d q = line.At(lo, &cursor);
        subs_.push_back({q, q, lo, lo});
      }
    }
    first_sub_[M] = static_cast<int>(subs_.size());
  }

  // Nearest point of piece j to x: (squared distance, arc length).
  std::pair<double, double> Nearest(const Eigen::Vector2d& x, int j) const {
    double best = std::numeric_limits<double>::infinity(), arc = 0;
    for (int k = first_sub_[j]; k < first_sub_[j + 1]; ++k) {
      const Sub& u = subs_[k];
      const Eigen::Vector2d ab = u.b - u.a;
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0 ? std::clamp((x - u.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      const double d = (x - (u.a + t * ab)).squaredNorm();
      if (d < best) {
        best = d;
        arc = u.la + t * (u.lb - u.la);
      }
    }
    return std::pair<double, double>(best, arc);
  }
  double Distance(const Eigen::Vector2d& x, int j) const { return std::sqrt(Nearest(x, j).first); }

 private:
  struct Sub {
    Eigen::Vector2d a, b;
    double la, lb;
  };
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

PathDeviation MeasurePathDeviation(const std::vector<Eigen::Vector2d>& positions,
                                   const std::vector<Eigen::Vector2d>& path, double body_length) {
  PathDeviation out;
  out.frames = static_cast<int>(positions.size());
  if (path.size() < 2 || positions.empty()) return out;
  const Polyline line(path);
  const double L = line.length();
  out.path_length = L;
  const double bl = body_length > 0 ? body_length : 1.0;
  if (!(L > 0)) return out;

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

  double travelled = 0, sum = 0, arc_sum = 0, s = 0;
  int arc_cursor = 0;
  for (int f = 0; f < F; ++f) {
    const Eigen::Vector2d& x = positions[f];
    if (f > 0) travelled += (x - positions[f - 1]).norm();
    const auto [d2, arc_f] = pieces.Nearest(x, piece[f]);
    s = arc_f;
    const double d = std::sqrt(d2);
    const double a = (x - line.At(std::min(travelled, L), &arc_cursor)).norm();
    sum += d;
    arc_sum += a;
    out.arc_sum_sq += a * a;
    out.max = std::max(out.max, d);
    out.arc_max = std::max(out.arc_max, a);
  }
  out.mean = sum / F;
  out.arc_mean = arc_sum / F;
  out.mean_bl = out.mean / bl;
  out.max_bl = out.max / bl;
  out.progress = s / L;
  out.final_distance = (positions.back() - path.back()).norm();
  return out;
}

FootSkate MeasureFootSkate(const std::vector<const core::Motion*>& clips) {
  FootSkate out;
  std::vector<double> speeds;
  long long foot_frames = 0;
  std::optional<core::FootJoints> feet;
  for (const core::Motion* m : clips) {
    if (!m || m->num_frames() < 2 || m->num_joints() == 0) continue;
    if (!feet) {
      Result<core::FootJoints> found = core::DetectFootJoints(m->skeleton());
      if (!found.ok()) break;
      feet = found.value();
    }
    Result<core::FootContacts> contacts = core::DetectContacts(*m, *feet);
    if (!contacts.ok()) continue;
    std::vector<Eigen::Quaterniond> ori;
    const std::vector<Eigen::Vector3d> g = core::GlobalPositions(*m, &ori);
    const core::Skeleton& sk = m->skeleton();
    const int nf = m->num_frames(), nj = m->num_joints();
    const double dt = m->frame_time();
    for (int k = 0; k < 2; ++k) {
      const core::Foot& foot = feet->feet[k];
      const int np = static_cast<int>(foot.joints.size()) + (foot.toe_end_site ? 1 : 0);
      auto point = [&](int i, int f) -> Eigen::Vector3d {
        const size_t row = static_cast<size_t>(f) * nj;
        if (i < static_cast<int>(foot.joints.size())) return g[row + foot.joints[i]];
        return g[row + foot.toe()] + ori[row + foot.toe()] * *sk.joint(foot.toe()).end_site;
      };
      std::vector<double> floor(np);
      std::vector<double> h(nf);
      for (int i = 0; i < np; ++i) {
        for (int f = 0; f < nf; ++f) h[f] = point(i, f).y();
        floor[i] = LowQuantile(h, 0.05);
      }
      foot_frames += nf;
      for (int f = 0; f < nf; ++f) {
        if (!contacts->contact[k][f]) continue;
        int lowest = 0;
        double low = INFINITY;
        for (int i = 0; i < np; ++i) {
          const double hi = point(i, f).y() - floor[i];
          if (hi < low) {
            low = hi;
            lowest = i;
          }
        }
        const int a = std::max(f - 1, 0), b = std::min(f + 1, nf - 1);
        const Eigen::Vector3d d = point(lowest, b) - point(lowest, a);
        speeds.push_back(std::hypot(d.x(), d.z()) / ((b - a) * dt));
      }
    }
  }
  out.samples = static_cast<long long>(speeds.size());
  out.contact_share = foot_frames > 0 ? static_cast<double>(out.samples) / static_cast<double>(foot_frames) : 0.0;
  if (speeds.empty()) return out;
  double sum = 0;
  for (double v : speeds) {
    sum += v;
    out.max = std::max(out.max, v);
  }
  out.mean = sum / static_cast<double>(speeds.size());
  out.p95 = Quantile(speeds, 0.95);
  return out;
}

FootSkate MeasureFootSkate(const core::Motion& motion) { return MeasureFootSkate(std::vector<const core::Motion*>{&motion}); }

Acceleration MeasureJointAcceleration(const std::vector<const core::Motion*>& clips) {
  Acceleration out;
  std::vector<double> values;
  for (size_t c = 0; c < clips.size(); ++c) {
    const core::Motion* m = clips[c];
    if (!m || m->num_frames() < 3 || m->num_joints() == 0) continue;
    const std::vector<Eigen::Vector3d> g = core::GlobalPositions(*m);
    const int nf = m->num_frames(), nj = m->num_joints();
    const double inv_dt2 = 1.0 / (m->frame_time() * m->frame_time());
    for (int f = 1; f + 1 < nf; ++f)
      for (int j = 0; j < nj; ++j) {
        const size_t i = static_cast<size_t>(f) * nj + j;
        const double a = (g[i + nj] - 2 * g[i] + g[i - nj]).norm() * inv_dt2;
        values.push_back(a);
        if (a > out.max || out.max_clip < 0) {
          out.max = a;
          out.max_clip = static_cast<int>(c);
          out.max_frame = f;
          out.max_joint = j;
        }
      }
  }
  out.samples = static_cast<long long>(values.size());
  out.p999 = Quantile(values, 0.999);
  return out;
}

Acceleration MeasureJointAcceleration(const core::Motion& motion) {
  return MeasureJointAcceleration(std::vector<const core::Motion*>{&motion});
}

FloorJump MeasureFloorJump(const std::vector<const core::Motion*>& clips, const core::TravelFrame& travel) {
  FloorJump out;
  for (size_t c = 0; c < clips.size(); ++c) {
    const core::Motion* m = clips[c];
    if (!m || m->num_frames() < 2 || m->num_joints() == 0) continue;
    const core::FloorTrajectory t = core::ComputeFloorTrajectory(*m, travel);
    for (size_t f = 0; f + 1 < t.position.size(); ++f) {
      const double d = (t.position[f + 1] - t.position[f]).norm();
      if (d > out.max || out.max_clip < 0) {
        out.max = d;
        out.max_clip = static_cast<int>(c);
        out.max_frame = static_cast<int>(f);
      }
    }
  }
  return out;
}

MotionQuality MeasureQuality(const core::Motion& motion, const core::TravelFrame& travel,
                             const std::vector<Eigen::Vector2d>& path) {
  MotionQuality q;
  q.frames = motion.num_frames();
  q.duration_s = motion.duration();
  if (motion.num_joints() == 0) return q;
  q.body_length = motion.skeleton().CharacteristicLength();
  const std::vector<const core::Motion*> one{&motion};
  if (!path.empty()) {
    const core::FloorTrajectory t = core::ComputeFloorTrajectory(motion, travel);
    q.path = MeasurePathDeviation(t.position, path, q.body_length);
  }
  q.skate = MeasureFootSkate(one);
  q.acceleration = MeasureJointAcceleration(one);
  q.floor_jump = MeasureFloorJump(one, travel);
  return q;
}

}  // namespace mg::graph
