#include "core/rotation.h"
#include "core/test_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace mg::core {
namespace {

using test::RandomRotation;
using test::RandomUnit;

constexpr double kPi = 3.14159265358979323846;

const std::vector<std::string>& AllOrders() {
  static const std::vector<std::string> orders = {"XYZ", "XYX", "XZY", "XZX", "YZX", "YZY",
                                                  "YXZ", "YXY", "ZXY", "ZXZ", "ZYX", "ZYZ"};
  return orders;
}

double MatDiff(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) { return (a - b).cwiseAbs().maxCoeff(); }

TEST(EulerOrderTest, ParsesAllTwelveAndRejectsInvalid) {
  for (const std::string& s : AllOrders()) {
    auto o = EulerOrder::Parse(s);
    ASSERT_TRUE(o.has_value()) << s;
    EXPECT_EQ(std::string(o->Name().data()), s);
    EXPECT_EQ(o->proper(), s[0] == s[2]) << s;
  }
  EXPECT_TRUE(EulerOrder::Parse("zyx").has_value());
  EXPECT_FALSE(EulerOrder::Parse("XXY").has_value());
  EXPECT_FALSE(EulerOrder::Parse("XYY").has_value());
  EXPECT_FALSE(EulerOrder::Parse("XY").has_value());
  EXPECT_FALSE(EulerOrder::Parse("XYZW").has_value());
  EXPECT_FALSE(EulerOrder::Parse("XAZ").has_value());
}

TEST(EulerTest, IntrinsicCompositionInListedOrder) {
  const Eigen::Vector3d a(0.3, -0.7, 1.1);
  auto o = *EulerOrder::Parse("ZXY");
  Eigen::Matrix3d expected = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                             Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                             Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_LT(MatDiff(EulerToMatrix(a, o), expected), 1e-14);
  EXPECT_LT(MatDiff(EulerToQuaternion(a, o).toRotationMatrix(), expected), 1e-14);
  // Hand-checked: Rz(90 deg) maps +X to +Y.
  EXPECT_LT((AxisRotation(2, kPi / 2) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

TEST(EulerTest, AllOrdersRoundTripRandomAngles) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (const std::string& s : AllOrders()) {
    const EulerOrder o = *EulerOrder::Parse(s);
    for (int i = 0; i < 500; ++i) {
      Eigen::Vector3d a(u(rng), u(rng), u(rng));
      const Eigen::Matrix3d R = EulerToMatrix(a, o);
      const Eigen::Vector3d e = MatrixToEuler(R, o);
      ASSERT_LT(MatDiff(EulerToMatrix(e, o), R), 1e-12) << s << " angles " << a.transpose();
      // Ranges documented in the header.
      if (o.proper()) {
        EXPECT_GE(e[1], 0.0);
        EXPECT_LE(e[1], kPi);
      } else {
        EXPECT_GE(e[1], -kPi / 2);
        EXPECT_LE(e[1], kPi / 2);
      }
      EXPECT_GT(e[0], -kPi - 1e-12);
      EXPECT_LE(e[0], kPi + 1e-12);
      // Within the principal range the angles themselves come back.
      const bool principal = o.proper() ? a[1] > 1e-3 : std::abs(a[1]) < kPi / 2 - 1e-3;
      if (principal) {
        ASSERT_LT((e - a).cwiseAbs().maxCoeff(), 1e-9) << s << " " << a.transpose();
      }
    }
  }
}

TEST(EulerTest, AllOrdersRoundTripNearGimbalLock) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  const double offsets[] = {0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3, -1e-12, -1e-9, -1e-7, -1e-5, -1e-3};
  for (const std::string& s : AllOrders()) {
    const EulerOrder o = *EulerOrder::Parse(s);
    const std::vector<double> locks = o.proper() ? std::vector<double>{0.0, kPi} : std::vector<double>{kPi / 2, -kPi / 2};
    for (double lock : locks) {
      for (double off : offsets) {
        for (int i = 0; i < 20; ++i) {
          Eigen::Vector3d a(u(rng), lock + off, u(rng));
          const Eigen::Matrix3d R = EulerToMatrix(a, o);
          const Eigen::Vector3d e = MatrixToEuler(R, o);
          ASSERT_TRUE(e.allFinite());
          ASSERT_LT(MatDiff(EulerToMatrix(e, o), R), 1e-12) << s << " lock " << lock << " off " << off;
        }
      }
    }
  }
}

TEST(EulerTest, MatrixToEulerNearIsContinuousAlongSmoothPaths) {
  // Smooth angle curves (including ones that leave the principal range and pass close
  // to gimbal lock): converting frame by frame with the previous result as the hint must
  // reproduce a continuous curve (no 2*pi or branch jumps).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const std::string& s : AllOrders()) {
    const EulerOrder o = *EulerOrder::Parse(s);
    for (int path = 0; path < 10; ++path) {
      const Eigen::Vector3d a0(3 * u(rng), 3 * u(rng), 3 * u(rng));
      const Eigen::Vector3d w(4 * u(rng), 4 * u(rng), 4 * u(rng));  // rad over the path
      Eigen::Vector3d prev = a0;
      const int n = 400;
      for (int i = 1; i <= n; ++i) {
        const Eigen::Vector3d a = a0 + w * (static_cast<double>(i) / n);
        const Eigen::Matrix3d R = EulerToMatrix(a, o);
        const Eigen::Vector3d e = MatrixToEulerNear(R, o, prev);
        ASSERT_LT(MatDiff(EulerToMatrix(e, o), R), 1e-11) << s;
        // Step per frame is at most |w|_inf / n ~ 0.01 rad; allow slack near the lock.
        ASSERT_LT((e - prev).cwiseAbs().maxCoeff(), 0.2) << s << " path " << path << " i " << i;
        prev = e;
      }
    }
  }
}

TEST(EulerTest, MatrixToEulerNearKeepsThirdAngleAtExactGimbalLock) {
  for (const std::string& s : {std::string("ZYX"), std::string("XZX")}) {
    const EulerOrder o = *EulerOrder::Parse(s);
    const double lock = o.proper() ? 0.0 : kPi / 2;
    const Eigen::Vector3d a(0.4, lock, 0.9);
    const Eigen::Vector3d e = MatrixToEulerNear(EulerToMatrix(a, o), o, Eigen::Vector3d(0.41, lock, 0.89));
    EXPECT_LT(MatDiff(EulerToMatrix(e, o), EulerToMatrix(a, o)), 1e-12);
    EXPECT_LT((e - a).cwiseAbs().maxCoeff(), 0.02) << s << " " << e.transpose();
  }
}

TEST(ExpLogTest, ExpOfLogIsIdentityAcrossTheRange) {
  std::mt19937 rng(4);
  const double thetas[] = {0.0,    1e-12, 1e-9, 1e-6,          1e-4,          0.1,           1.0,
                           2.0,    3.0,   3.1,  kPi - 1e-3,    kPi - 1e-4,    kPi - 1e-5,    kPi - 1e-6,
                           kPi - 1e-8, kPi};
  for (double theta : thetas) {
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d axis = RandomUnit(rng);
      const Eigen::Matrix3d R = Eigen::AngleAxisd(theta, axis).toRotationMatrix();
      const Eigen::Vector3d v = LogMap(R);
      ASSERT_TRUE(v.allFinite());
      ASSERT_LT(MatDiff(ExpMap(v), R), 1e-9) << "theta " << theta;
      EXPECT_NEAR(v.norm(), theta, 1e-7) << "theta " << theta;
      // Exp itself matches Eigen's angle-axis.
      ASSERT_LT(MatDiff(ExpMap(theta * axis), R), 1e-14) << "theta " << theta;
      const Eigen::Quaterniond q(R);
      ASSERT_LT(MatDiff(ExpQuat(LogQuat(q)).toRotationMatrix(), R), 1e-12) << "theta " << theta;
    }
  }
}

TEST(ExpLogTest, LogOfExpIsIdentityBelowPi) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, kPi - 1e-6);
  const double fixed[] = {0.0, 1e-12, 1e-9, 1e-6, 1e-3, kPi - 1e-3, kPi - 1e-5, kPi - 1e-6};
  auto check = [&](double theta) {
    const Eigen::Vector3d v = theta * RandomUnit(rng);
    // Log near pi is conditioned by the matrix entries (~1e-16 / sin(theta)).
    const double tol = 1e-12 + 1e-15 / std::max(1e-12, std::sin(theta));
    ASSERT_LT((LogMap(ExpMap(v)) - v).norm(), std::max(tol, 1e-11)) << "theta " << theta;
    ASSERT_LT((LogQuat(ExpQuat(v)) - v).norm(), 1e-12) << "theta " << theta;
  };
  for (double t : fixed) check(t);
  for (int i = 0; i < 2000; ++i) check(u(rng));
}

TEST(ExpLogTest, LogAtExactlyPiGivesEitherAxis) {
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Matrix3d R = AxisRotation(axis, kPi);
    const Eigen::Vector3d v = LogMap(R);
    EXPECT_NEAR(v.norm(), kPi, 1e-12);
    EXPECT_NEAR(std::abs(v[axis]), kPi, 1e-12);
  }
  // A diagonal-free pi rotation (axis (1,1,1)/sqrt 3).
  const Eigen::Vector3d a = Eigen::Vector3d(1, 1, 1).normalized();
  const Eigen::Vector3d v = LogMap(Eigen::AngleAxisd(kPi, a).toRotationMatrix());
  EXPECT_NEAR(std::abs(v.normalized().dot(a)), 1.0, 1e-12);
}

TEST(QuaternionTest, QAndMinusQAreTheSameRotation) {
  std::mt19937 rng(6);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Quaterniond q = RandomRotation(rng);
    Eigen::Quaterniond nq;
    nq.coeffs() = -q.coeffs();
    EXPECT_LT((LogQuat(q) - LogQuat(nq)).norm(), 1e-12);
    EXPECT_LT(MatDiff(q.toRotationMatrix(), nq.toRotationMatrix()), 1e-15);
    EXPECT_LT(LogQuat(q).norm(), kPi + 1e-12);
    EXPECT_LT(AngleBetween(q, nq), 1e-12);
    EXPECT_LT((LogMap(q.toRotationMatrix()) - LogQuat(q)).norm(), 1e-9);
  }
}

TEST(SkewTest, IsTheCrossProductMatrix) {
  const Eigen::Vector3d a(1, -2, 3), b(0.5, 4, -1);
  EXPECT_LT((Skew(a) * b - a.cross(b)).norm(), 1e-15);
  EXPECT_LT((Skew(a) + Skew(a).transpose()).norm(), 1e-15);
}

TEST(SlerpTest, EndpointsAndHalfAngle) {
  std::mt19937 rng(7);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Quaterniond a = RandomRotation(rng), b = RandomRotation(rng);
    EXPECT_LT(AngleBetween(Slerp(a, b, 0.0), a), 1e-12);
    EXPECT_LT(AngleBetween(Slerp(a, b, 1.0), b), 1e-12);
    const double full = AngleBetween(a, b);
    const Eigen::Quaterniond m = Slerp(a, b, 0.5);
    EXPECT_NEAR(AngleBetween(a, m), full / 2, 1e-9);
    EXPECT_NEAR(AngleBetween(m, b), full / 2, 1e-9);
    // Constant angular speed: t = 0.25 covers a quarter of the arc.
    EXPECT_NEAR(AngleBetween(a, Slerp(a, b, 0.25)), full / 4, 1e-9);
    EXPECT_NEAR(Slerp(a, b, 0.3).norm(), 1.0, 1e-12);
  }
}

TEST(SlerpTest, TakesTheShortestArc) {
  const Eigen::Quaterniond a = Eigen::Quaterniond::Identity();
  // 300 degrees about Z is the same rotation as -60 degrees: the midpoint is -30 degrees.
  Eigen::Quaterniond b(Eigen::AngleAxisd(300.0 * kPi / 180.0, Eigen::Vector3d::UnitZ()));
  ASSERT_LT(b.w(), 0.0);  // far hemisphere: shortest arc needs the sign flip
  const Eigen::Quaterniond m = Slerp(a, b, 0.5);
  const Eigen::Quaterniond expected(Eigen::AngleAxisd(-30.0 * kPi / 180.0, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(AngleBetween(m, expected), 1e-9);
  EXPECT_NEAR(AngleBetween(a, m), 30.0 * kPi / 180.0, 1e-9);
}

TEST(SlerpTest, NearlyEqualInputsGiveNoNaNAndStayAccurate) {
  std::mt19937 rng(8);
  const double angles[] = {0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-4, 1e-2};
  for (double ang : angles) {
    for (int i = 0; i < 50; ++i) {
      const Eigen::Quaterniond a = RandomRotation(rng);
      const Eigen::Quaterniond b = a * Eigen::Quaterniond(Eigen::AngleAxisd(ang, RandomUnit(rng)));
      for (double t : {0.0, 0.1, 0.25, 0.5, 0.9, 1.0}) {
        const Eigen::Quaterniond s = Slerp(a, b, t);
        ASSERT_TRUE(s.coeffs().allFinite()) << ang;
        // Exact reference: a * exp(t log(a^-1 b)).
        const Eigen::Quaterniond ref = a * ExpQuat(t * LogQuat(a.conjugate() * b));
        ASSERT_LT(AngleBetween(s, ref), 1e-12) << "angle " << ang << " t " << t;
      }
    }
  }
}

TEST(SlerpTest, MatrixFormEqualsQuaternionSlerp) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Quaterniond a = RandomRotation(rng);
    // Mix of large and tiny differences.
    const Eigen::Quaterniond b = i % 2 ? RandomRotation(rng)
                                       : a * Eigen::Quaterniond(Eigen::AngleAxisd(1e-3 * u(rng), RandomUnit(rng)));
    const double t = u(rng);
    const Eigen::Matrix3d m = SlerpMatrix(a.toRotationMatrix(), b.toRotationMatrix(), t);
    // Rotation angle > pi - tiny makes the matrix form pick either arc; skip those.
    if (AngleBetween(a, b) > kPi - 1e-3) continue;
    EXPECT_LT(MatDiff(m, Slerp(a, b, t).toRotationMatrix()), 1e-9);
  }
}

TEST(AngleBetweenTest, IsAccurateForSmallAndLargeAngles) {
  std::mt19937 rng(10);
  for (double ang : {0.0, 1e-10, 1e-7, 1e-4, 0.5, 2.0, kPi - 1e-6, kPi}) {
    const Eigen::Quaterniond a = RandomRotation(rng);
    const Eigen::Quaterniond b = a * Eigen::Quaterniond(Eigen::AngleAxisd(ang, RandomUnit(rng)));
    EXPECT_NEAR(AngleBetween(a, b), ang, 1e-12 + 1e-9 * ang) << ang;
  }
}

TEST(YawTest, YawRotationAndYawOf) {
  // Positive yaw maps +Z towards +X.
  const Eigen::Vector3d f = YawRotation(kPi / 2) * Eigen::Vector3d::UnitZ();
  EXPECT_LT((f - Eigen::Vector3d::UnitX()).norm(), 1e-15);
  for (double yaw : {-3.0, -1.0, 0.0, 0.5, 2.5}) {
    auto y = YawOf(YawRotation(yaw), Eigen::Vector3d::UnitZ());
    ASSERT_TRUE(y.has_value());
    EXPECT_NEAR(WrapAngle(*y - yaw), 0.0, 1e-12);
  }
  // Forward pointing straight up has no yaw.
  EXPECT_FALSE(YawOf(Eigen::Quaterniond::Identity(), Eigen::Vector3d::UnitY()).has_value());
}

TEST(WrapAngleTest, MapsIntoHalfOpenInterval) {
  EXPECT_NEAR(WrapAngle(kPi), kPi, 1e-15);
  EXPECT_NEAR(WrapAngle(-kPi), kPi, 1e-15);
  EXPECT_NEAR(WrapAngle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapAngle(0.5 + 4 * kPi), 0.5, 1e-12);
  EXPECT_NEAR(WrapAngle(-0.5 - 6 * kPi), -0.5, 1e-12);
  for (double a = -20; a < 20; a += 0.37) {
    const double w = WrapAngle(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    EXPECT_NEAR(std::remainder(w - a, 2 * kPi), 0.0, 1e-12);
  }
}

}  // namespace
}  // namespace mg::core
