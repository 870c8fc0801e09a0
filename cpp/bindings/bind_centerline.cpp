#include <memory>

#include "catsim/centerline.hpp"
#include "catsim/centerline3.hpp"
#include "checks.hpp"

namespace catsim::bindings {

namespace {
// radii: None or one lumen radius per vertex (m), finite and >= 0.
template <class P>
void set_radii(P& path, const py::object& radii) {
    if (radii.is_none()) return;
    const auto r = checked_array(radii, "radii", 1, path.n_vertices());
    const auto v = as_vector(r);
    for (Eigen::Index i = 0; i < v.size(); ++i)
        if (!(v[i] >= 0.0)) throw py::value_error("radii[" + std::to_string(i) + "] must be >= 0, got " + std::to_string(v[i]));
    path.set_radii(Eigen::VectorXd(v));
}

template <class P>
py::object radii_of(const P& path) {
    if (!path.has_radii()) return py::none();
    return py::cast(Eigen::VectorXd(path.radii()));
}

template <class P>
Eigen::VectorXd radius_at(const P& path, const py::object& s) {
    if (!path.has_radii()) throw py::value_error("this polyline has no radii");
    const auto a = checked_array(s, "s", 1);
    Eigen::VectorXd out(a.size());
    for (py::ssize_t i = 0; i < a.size(); ++i) out[i] = path.radius(a.data()[i]);
    return out;
}
}  // namespace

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
        .def(py::init([](const py::object& vertices, const py::object& radii) {
                 const auto v = checked_array(vertices, "vertices", 2, 2, 2);
                 Points2d pts = as_matrix(v);
                 for (Eigen::Index i = 0; i + 1 < pts.rows(); ++i)
                     if (pts.row(i) == pts.row(i + 1))
                         throw py::value_error("vertices " + std::to_string(i) + " and " + std::to_string(i + 1) +
                                               " coincide; remove duplicate consecutive points");
                 auto out = std::make_shared<Polyline>(std::move(pts));
                 set_radii(*out, radii);
                 return out;
             }),
             py::arg("vertices"), py::arg("radii") = py::none())
        .def_property_readonly("length", &Polyline::length)
        .def_property_readonly("has_clearance_index", &Polyline::has_clearance_index,
                               "Whether the clearance index was built (lazily, on the first dense query).")
        .def_property_readonly("n_vertices", &Polyline::n_vertices)
        .def_property_readonly("radii", &radii_of<Polyline>, "Lumen radius per vertex (m), or None.")
        .def("radius_at", &radius_at<Polyline>, py::arg("s"),
             "Lumen radius (m) at arc lengths s, linear between vertices, clamped to [0, length].")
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
        .def(py::init([](const py::object& vertices, const py::object& reference_normal, const py::object& radii) {
                 const auto v = checked_array(vertices, "vertices", 2, 3, 2);
                 Points3d pts = as_matrix(v);
                 std::optional<Vec3> normal;
                 if (!reference_normal.is_none()) normal = checked_vec3(reference_normal, "reference_normal");
                 auto out = std::make_shared<Polyline3>(std::move(pts), normal);
                 set_radii(*out, radii);
                 return out;
             }),
             py::arg("vertices"), py::arg("reference_normal") = py::none(), py::arg("radii") = py::none())
        .def_property_readonly("length", &Polyline3::length)
        .def_property_readonly("n_vertices", &Polyline3::n_vertices)
        .def_property_readonly("radii", &radii_of<Polyline3>, "Lumen radius per vertex (m), or None.")
        .def("radius_at", &radius_at<Polyline3>, py::arg("s"),
             "Lumen radius (m) at arc lengths s, linear between vertices, clamped to [0, length].")
        .def_property_readonly("vertices", [](const Polyline3& p) { return Points3d(p.vertices()); })
        .def_property_readonly("arc_lengths", [](const Polyline3& p) { return Eigen::VectorXd(p.arc_lengths()); })
        .def_property_readonly("is_planar", &Polyline3::is_planar,
                               "Whether the path lies in one plane (within 1e-12 of its extent): distances "
                               "then take the planar index, after the rigid rotation of that plane to z = 0.")
        .def_property_readonly("plane_rotation", [](const Polyline3& p) { return Mat3(p.plane_rotation()); },
                               "Rows: two in-plane axes and the unit normal of the path's plane (is_planar).")
        .def_property_readonly("plane_origin", [](const Polyline3& p) { return Vec3(p.plane_origin()); },
                               "A point of the path's plane (m; is_planar).")
        .def_property_readonly("plane_deviation", &Polyline3::plane_deviation,
                               "Largest distance of a vertex from the path's plane (m; is_planar).")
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
