// The aligned window distance of Kovar, Gleicher, Pighin 2002: the plain per-pair
// reference implementation (explicit windows, explicit alignment, double precision).
// The fast all-pairs kernel (distance_kernel.h) is tested against it.
//
// Windows are addressed by their first global frame: window a = frames a .. a+k-1 of
// one clip. A transition A_i -> B_j (transition.h) compares the window starting at
// A_i with the window *ending* at B_j, i.e. window a = i with window b = j - k + 1.
//
// Distance. With point weights w_p (sum 1 per frame, pose_cloud.h) and time weights
// 1/k, let p = point p of frame a+t and q = point p of frame b+t:
//   D(a, b) = min over theta, tx, tz of  sum_t sum_p (w_p / k) |p - T(q)|^2,
//   T(q) = Ry(theta) q + (tx, 0, tz)   (core::FloorTransform, maps +Z towards +X).
// Closed form (h = (x, z) horizontal, hbar the window's weighted mean, centred
// h~ = h - hbar, with R(theta) h = (x cos + z sin, -x sin + z cos)):
//   sum w h~_A . R h~_B = cos(theta) A' + sin(theta) B',
//   A' = sum w (x~ x~' + z~ z~'),  B' = sum w (x~ z~' - z~ x~'),
// so the optimum is theta = atan2(B', A') (all four quadrants), the translation
// (tx, tz) = hbar_A - R(theta) hbar_B, and
//   D = H + H' - 2 sqrt(A'^2 + B'^2) + sum w (y - y')^2,  H = sum w |h~|^2.
// Heights are not aligned. D is symmetric: D(a, b) = D(b, a), with the inverse
// alignment. Units: D in file units squared; cost = sqrt(D) / characteristic_length.
#pragma once

#include <vector>

#include "core/floor_transform.h"
#include "core/result.h"
#include "graph/pose_cloud.h"

namespace mg::graph {

struct WindowMatch {
  double distance_sq = 0;      // D(a, b): weighted mean squared point distance after alignment, file units^2
  double cost = 0;             // sqrt(distance_sq) / characteristic_length (unit-free)
  core::FloorTransform align;  // the optimal T: maps window b's floor coordinates onto window a's
};

// Reference D(a, b) for windows of k frames starting at global frames a and b. The
// returned distance is the residual measured after explicitly applying `align`
// to window b's points with core::Apply (not the closed-form minimum), so it
// checks the angle convention as well. Fails (kInvalidArgument) when a window
// crosses a clip boundary or leaves the database.
Result<WindowMatch> ReferenceWindowDistance(const PoseCloud& cloud, int a, int b, int k);

// The same quantity through the closed form only (no explicit transform), in double.
// Used to cross-check the residual above. Same preconditions.
Result<double> ClosedFormWindowDistance(const PoseCloud& cloud, int a, int b, int k);

// The closed form on two windows given as point arrays (k frames x weights.size()
// points x (x, y, z), the layout of PoseCloud::positions), e.g. a pose from
// outside the database against a database frame (pose_match.h).
double ClosedFormWindowDistance(const double* a, const double* b, const std::vector<double>& weights, int k);

}  // namespace mg::graph
