#include "catsim/arc_chain.hpp"
#include "checks.hpp"

namespace catsim::bindings {

void bind_arc_chain(py::module_& m) {
    py::class_<ArcChain>(m, "ArcChain", "Arc-chain catheter model in SI units (m, N*m).")
        .def(py::init([](const py::object& section_lengths, const py::object& bending_stiffness) {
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
                 return ArcChain(std::vector<double>(l.data(), l.data() + l.size()), ei);
             }),
             py::arg("section_lengths"), py::arg("bending_stiffness"))
        .def_property_readonly("n_sections", &ArcChain::n_sections)
        .def_property_readonly("length", &ArcChain::length)
        .def_property_readonly("bending_stiffness", &ArcChain::bending_stiffness)
        .def_property_readonly("section_lengths",
                               [](const ArcChain& c) {
                                   return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(
                                       c.section_lengths().data(), c.n_sections()));
                               })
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
