#include "catsim/arc_chain.hpp"
#include "checks.hpp"

namespace catsim::bindings {

void bind_arc_chain(py::module_& m) {
    py::class_<ArcChain>(m, "ArcChain", "Arc-chain catheter model in SI units (m, N*m).")
        .def(py::init([](const py::object& section_lengths, const py::object& bending_stiffness,
                         const py::object& bending_directions) {
                 const auto l = checked_array(section_lengths, "section_lengths", 1);
                 if (l.size() < 1) throw py::value_error("section_lengths must not be empty");
                 for (py::ssize_t i = 0; i < l.size(); ++i)
                     if (!(l.data()[i] > 0.0))
                         throw py::value_error("section_lengths[" + std::to_string(i) + "] must be positive, got " +
                                               std::to_string(l.data()[i]));
                 const double ei = checked_scalar(bending_stiffness, "bending_stiffness", true);
                 // Curvatures are M / EI: an EI whose inverse overflows gives no finite shape.
                 if (!std::isfinite(1.0 / ei))
                     throw py::value_error("bending_stiffness is too small: 1 / bending_stiffness is not finite, got " +
                                           std::to_string(ei));
                 double total = 0.0;
                 for (py::ssize_t i = 0; i < l.size(); ++i) total += l.data()[i];
                 if (!std::isfinite(total))
                     throw py::value_error("section_lengths must sum to a finite length");
                 std::vector<double> psi(static_cast<std::size_t>(l.size()), 0.0);
                 if (!bending_directions.is_none()) {
                     const auto d = checked_array(bending_directions, "bending_directions", 1, l.size());
                     psi.assign(d.data(), d.data() + d.size());
                 }
                 return ArcChain(std::vector<double>(l.data(), l.data() + l.size()), ei, std::move(psi));
             }),
             py::arg("section_lengths"), py::arg("bending_stiffness"), py::arg("bending_directions") = py::none())
        .def_property_readonly("n_sections", &ArcChain::n_sections)
        .def_property_readonly("length", &ArcChain::length)
        .def_property_readonly("bending_stiffness", &ArcChain::bending_stiffness)
        .def_property_readonly("section_lengths",
                               [](const ArcChain& c) {
                                   return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(
                                       c.section_lengths().data(), c.n_sections()));
                               })
        .def_property_readonly("bending_directions",
                               [](const ArcChain& c) {
                                   return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(
                                       c.bending_directions().data(), c.n_sections()));
                               })
        .def(
            "points3",
            [](const ArcChain& c, const py::object& moments, const py::object& s, const py::object& point,
               const py::object& frame) {
                const auto mom = checked_array(moments, "moments", 1, c.n_sections());
                const auto arc = checked_array(s, "s", 1);
                const Pose3 base = checked_pose3(point, frame);
                Points3d out = c.points3(mom.data(), as_vector(arc), base);
                if (!out.allFinite())
                    throw py::value_error("moments, s or base_point too large: the shape points are not finite");
                return out;
            },
            py::arg("moments"), py::arg("s"), py::arg("base_point"), py::arg("base_frame"),
            "Shape points (len(s), 3) at arc lengths s (m) from the base.")
        .def(
            "frames3",
            [](const ArcChain& c, const py::object& moments, const py::object& s, const py::object& point,
               const py::object& frame) {
                const auto mom = checked_array(moments, "moments", 1, c.n_sections());
                const auto arc = checked_array(s, "s", 1);
                const Pose3 base = checked_pose3(point, frame);
                const std::vector<Mat3> out = c.frames3(mom.data(), as_vector(arc), base);
                for (const Mat3& f : out)
                    if (!f.allFinite()) throw py::value_error("moments or s too large: the frames are not finite");
                return frames_array(out);
            },
            py::arg("moments"), py::arg("s"), py::arg("base_point"), py::arg("base_frame"),
            "Frames (len(s), 3, 3), columns [e1 e2 t], at arc lengths s (m) from the base.")
        .def(
            "tip3",
            [](const ArcChain& c, const py::object& moments, const py::object& point, const py::object& frame) {
                const auto mom = checked_array(moments, "moments", 1, c.n_sections());
                const Pose3 tip = c.tip3(mom.data(), checked_pose3(point, frame));
                if (!(tip.point.allFinite() && tip.frame.allFinite()))
                    throw py::value_error("moments or base_point too large: the tip pose is not finite");
                return py::make_tuple(Eigen::Vector3d(tip.point), frame_array(tip.frame));
            },
            py::arg("moments"), py::arg("base_point"), py::arg("base_frame"), "Tip point (3,) and frame (3, 3).")
        .def(
            "points",
            [](const ArcChain& c, const py::object& moments, const py::object& s, const py::object& base,
               const py::object& heading) {
                const auto mom = checked_array(moments, "moments", 1, c.n_sections());
                const auto arc = checked_array(s, "s", 1);
                const Pose pose = checked_pose(base, heading);
                Points2d out = c.points(mom.data(), as_vector(arc), pose);
                if (!out.allFinite())
                    throw py::value_error("moments, s, base or heading too large: the shape points are not finite");
                return out;
            },
            py::arg("moments"), py::arg("s"), py::arg("base"), py::arg("heading"),
            "Shape points (len(s), 2) at arc lengths s (m) from the base.")
        .def(
            "tip",
            [](const ArcChain& c, const py::object& moments, const py::object& base, const py::object& heading) {
                const auto mom = checked_array(moments, "moments", 1, c.n_sections());
                const Pose tip = c.tip(mom.data(), checked_pose(base, heading));
                if (!(tip.point.allFinite() && std::isfinite(tip.heading)))
                    throw py::value_error("moments, base or heading too large: the tip pose is not finite");
                return py::make_tuple(tip.point, tip.heading);
            },
            py::arg("moments"), py::arg("base"), py::arg("heading"), "Tip point (2,) and heading.");
}

}  // namespace catsim::bindings
