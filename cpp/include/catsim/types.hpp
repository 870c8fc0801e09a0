// Shared value types of the catsim numeric core. All lengths are in metres.
#pragma once

#include <Eigen/Core>

namespace catsim {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Points2d = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using Vec2 = Eigen::Vector2d;

// A point and a heading (radians from +x, counter-clockwise).
struct Pose {
    Vec2 point{0.0, 0.0};
    double heading = 0.0;
};

// sin(x)/x with the removable singularity filled in; below 1e-4 the 4th-order
// Taylor polynomial is exact to double precision and avoids 0/0.
inline double sinc(double x) {
    const double x2 = x * x;
    if (x2 < 1e-8) return 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
    return std::sin(x) / x;
}

}  // namespace catsim
