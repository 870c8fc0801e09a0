// Shared value types of the catsim numeric core. All lengths are in metres.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace catsim {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Points2d = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using Vec2 = Eigen::Vector2d;
using Points3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Vec3 = Eigen::Vector3d;
// A cross-section frame: a rotation whose COLUMNS are [e1 e2 t], t the tangent
// (method.md section 7).
using Mat3 = Eigen::Matrix3d;

// A point and a heading (radians from +x, counter-clockwise).
struct Pose {
    Vec2 point{0.0, 0.0};
    double heading = 0.0;
};

// A point and a frame in R^3 (method.md section 7).
struct Pose3 {
    Vec3 point{0.0, 0.0, 0.0};
    Mat3 frame = Mat3::Identity();
};

// The frame of a planar pose of heading theta (method.md section 7):
// t = (cos, sin, 0), e1 = (-sin, cos, 0) (the left normal), e2 = (0, 0, 1).
inline Mat3 planar_frame(double heading) {
    const double c = std::cos(heading), s = std::sin(heading);
    Mat3 r;
    r << -s, 0.0, c,  //
        c, 0.0, s,    //
        0.0, 1.0, 0.0;
    return r;
}

// frame * Rot(z, angle): the frame turned about its tangent by `angle`
// (e1 towards e2). Exact for angle == 0.
inline Mat3 rolled(const Mat3& frame, double angle) {
    if (angle == 0.0) return frame;
    const double c = std::cos(angle), s = std::sin(angle);
    Mat3 out;
    out.col(0) = c * frame.col(0) + s * frame.col(1);
    out.col(1) = c * frame.col(1) - s * frame.col(0);
    out.col(2) = frame.col(2);
    return out;
}

// sin(x)/x with the removable singularity filled in; below 1e-4 the 4th-order
// Taylor polynomial is exact to double precision and avoids 0/0.
inline double sinc(double x) {
    const double x2 = x * x;
    if (x2 < 1e-8) return 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
    return std::sin(x) / x;
}

}  // namespace catsim
