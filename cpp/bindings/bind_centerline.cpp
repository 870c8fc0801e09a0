#include <memory>

#include "catsim/centerline.hpp"
#include "catsim/centerline3.hpp"
#include "checks.hpp"

namespace catsim::bindings {

void bind_centerline(py::module_& m) {
    m.def(
        "set_distance_mode",
        [](const py::object& mode) {
            const std::string name = enum_name(mode, "mode", "'certified' or 'hierarchy'");
            if (name == "certified") set_distance_mode(DistanceMode::Certified);
            else if (name == "hierarchy") set_distance_mode(DistanceMode::Hierarchy);
            else throw py::value_error("mode must be 'certified' or 'hierarchy', got '" + name + "'");
        },
        py::arg("mode"),
        "Diagnostic: how dense distance queries are answered, process-wide (same values either way).");
    m.def(
        "distance_mode",
        [] { return distance_mode() == DistanceMode::Certified ? "certified" : "hierarchy"; },
        "The current distance mode, 'certified' (default) or 'hierarchy'.");
    py::class_<Polyline, std::shared_ptr<Polyline>>(m, "Polyline",
                                                     "Planar polyline with arc-length queries, in metres.")
        .def(py::init([](const py::object& vertices) {
                 const auto v = checked_array(vertices, "vertices", 2, 2, 2);
                 Points2d pts = as_matrix(v);
                 for (Eigen::Index i = 0; i + 1 < pts.rows(); ++i)
                     if (pts.row(i) == pts.row(i + 1))
                         throw py::value_error("vertices " + std::to_string(i) + " and " + std::to_string(i + 1) +
                                               " coincide; remove duplicate consecutive points");
                 return std::make_shared<Polyline>(std::move(pts));
             }),
             py::arg("vertices"))
        .def_property_readonly("length", &Polyline::length)
        .def_property_readonly("has_clearance_index", &Polyline::has_clearance_index,
                               "Whether the clearance index was built (lazily, on the first dense query).")
        .def_property_readonly("n_vertices", &Polyline::n_vertices)
        .def_property_readonly("vertices", [](const Polyline& p) { return Points2d(p.vertices()); })
        .def_property_readonly("arc_lengths", [](const Polyline& p) { return Eigen::VectorXd(p.arc_lengths()); })
        .def(
            "points_at",
            [](const Polyline& p, const py::object& s) {
                const auto a = checked_array(s, "s", 1);
                Points2d out(a.size(), 2);
                for (py::ssize_t i = 0; i < a.size(); ++i) out.row(i) = p.point(a.data()[i]).transpose();
                if (!out.allFinite()) throw py::value_error("s is too large: the points are not finite");
                return out;
            },
            py::arg("s"), "Points (len(s), 2) at arc lengths s; the end segments extend beyond [0, length].")
        .def(
            "tangents_at",
            [](const Polyline& p, const py::object& s) {
                const auto a = checked_array(s, "s", 1);
                Points2d out(a.size(), 2);
                for (py::ssize_t i = 0; i < a.size(); ++i) out.row(i) = p.tangent(a.data()[i]).transpose();
                return out;
            },
            py::arg("s"), "Unit tangents (len(s), 2) at arc lengths s.")
        .def(
            "distance",
            [](const Polyline& p, const py::object& points, const py::object& s_limit) {
                const auto q = checked_array(points, "points", 2, 2);
                const double s_max = checked_scalar(s_limit, "s_max");
                const auto Q = as_matrix(q);
                // Split the interleaved (K, 2) rows into coordinate arrays for the scan.
                const Eigen::VectorXd xs = Q.col(0), ys = Q.col(1);
                Eigen::VectorXd out(Q.rows());
                {
                    // Safe: only reads the polyline and arrays owned by this frame;
                    // no Python object is touched.
                    py::gil_scoped_release release;
                    p.distances(xs.data(), ys.data(), Q.rows(), s_max, out.data());
                }
                if (!out.allFinite()) throw py::value_error("points are too far away: the distances are not finite");
                return out;
            },
            py::arg("points"), py::arg("s_max"), "Distance from each point (K, 2) to the prefix [0, s_max].")
        .def(
            "nearest_arc_length",
            [](const Polyline& p, const py::object& points, const py::object& s_limit) {
                const auto q = checked_array(points, "points", 2, 2);
                const double s_max = checked_scalar(s_limit, "s_max");
                const auto Q = as_matrix(q);
                Eigen::VectorXd out(Q.rows());
                for (Eigen::Index i = 0; i < Q.rows(); ++i) out[i] = p.nearest(Q.row(i).transpose(), s_max).arc_length;
                return out;
            },
            py::arg("points"), py::arg("s_max"), "Arc length of the nearest point of the prefix [0, s_max].");

    py::class_<Polyline3, std::shared_ptr<Polyline3>>(
        m, "Polyline3", "Polyline in R^3 with arc-length queries and parallel-transport frames, in metres.")
        .def(py::init([](const py::object& vertices, const py::object& reference_normal) {
                 const auto v = checked_array(vertices, "vertices", 2, 3, 2);
                 Points3d pts = as_matrix(v);
                 std::optional<Vec3> normal;
                 if (!reference_normal.is_none()) normal = checked_vec3(reference_normal, "reference_normal");
                 return std::make_shared<Polyline3>(std::move(pts), normal);
             }),
             py::arg("vertices"), py::arg("reference_normal") = py::none())
        .def_property_readonly("length", &Polyline3::length)
        .def_property_readonly("n_vertices", &Polyline3::n_vertices)
        .def_property_readonly("vertices", [](const Polyline3& p) { return Points3d(p.vertices()); })
        .def_property_readonly("arc_lengths", [](const Polyline3& p) { return Eigen::VectorXd(p.arc_lengths()); })
        .def_property_readonly("is_planar_z", &Polyline3::is_planar_z,
                               "Whether every vertex has the same z (distances in that plane take the planar index).")
        .def(
            "points_at",
            [](const Polyline3& p, const py::object& s) {
                const auto a = checked_array(s, "s", 1);
                Points3d out(a.size(), 3);
                for (py::ssize_t i = 0; i < a.size(); ++i) out.row(i) = p.point(a.data()[i]).transpose();
                if (!out.allFinite()) throw py::value_error("s is too large: the points are not finite");
                return out;
            },
            py::arg("s"), "Points (len(s), 3) at arc lengths s; the end segments extend beyond [0, length].")
        .def(
            "tangents_at",
            [](const Polyline3& p, const py::object& s) {
                const auto a = checked_array(s, "s", 1);
                Points3d out(a.size(), 3);
                for (py::ssize_t i = 0; i < a.size(); ++i) out.row(i) = p.tangent(a.data()[i]).transpose();
                return out;
            },
            py::arg("s"), "Unit tangents (len(s), 3) at arc lengths s.")
        .def(
            "frames_at",
            [](const Polyline3& p, const py::object& s) {
                const auto a = checked_array(s, "s", 1);
                std::vector<Mat3> out(static_cast<std::size_t>(a.size()));
                for (py::ssize_t i = 0; i < a.size(); ++i) out[static_cast<std::size_t>(i)] = p.frame(a.data()[i]);
                return frames_array(out);
            },
            py::arg("s"), "Parallel-transport frames (len(s), 3, 3), columns [e1 e2 t], at arc lengths s.")
        .def(
            "distance",
            [](const Polyline3& p, const py::object& points, const py::object& s_limit) {
                const auto q = checked_array(points, "points", 2, 3);
                const double s_max = checked_scalar(s_limit, "s_max");
                const auto Q = as_matrix(q);
                const Eigen::VectorXd xs = Q.col(0), ys = Q.col(1), zs = Q.col(2);
                Eigen::VectorXd out(Q.rows());
                {
                    // Safe: only reads the polyline and arrays owned by this frame;
                    // no Python object is touched.
                    py::gil_scoped_release release;
                    p.distances(xs.data(), ys.data(), zs.data(), Q.rows(), s_max, out.data());
                }
                if (!out.allFinite()) throw py::value_error("points are too far away: the distances are not finite");
                return out;
            },
            py::arg("points"), py::arg("s_max"), "Distance from each point (K, 3) to the prefix [0, s_max].")
        .def(
            "nearest_arc_length",
            [](const Polyline3& p, const py::object& points, const py::object& s_limit) {
                const auto q = checked_array(points, "points", 2, 3);
                const double s_max = checked_scalar(s_limit, "s_max");
                const auto Q = as_matrix(q);
                Eigen::VectorXd out(Q.rows());
                for (Eigen::Index i = 0; i < Q.rows(); ++i) out[i] = p.nearest(Q.row(i).transpose(), s_max).arc_length;
                return out;
            },
            py::arg("points"), py::arg("s_max"), "Arc length of the nearest point of the prefix [0, s_max].");
}

}  // namespace catsim::bindings
