#include <limits>
#include <memory>

#include "catsim/step_evaluator.hpp"
#include "checks.hpp"

namespace catsim::bindings {

namespace {
BaseMotion parse_motion(const std::string& name) {
    if (name == "rail") return BaseMotion::Rail;
    if (name == "straight") return BaseMotion::Straight;
    throw py::value_error("base_motion must be 'rail' or 'straight', got '" + name + "'");
}
const char* motion_name(BaseMotion m) { return m == BaseMotion::Rail ? "rail" : "straight"; }
}  // namespace

void bind_step_evaluator(py::module_& m) {
    m.def(
        "action_bounds",
        [](const py::object& moments, double tip_to_target, double moment_step_max, double moment_limit) {
            const auto mom = checked_array(moments, "moments", 1);
            checked_scalar(tip_to_target, "tip_to_target");
            if (tip_to_target < 0) throw py::value_error("tip_to_target must be >= 0");
            checked_scalar(moment_step_max, "moment_step_max", true);
            if (std::isnan(moment_limit) || !(moment_limit > 0))
                throw py::value_error("moment_limit must be positive (inf for no limit)");
            const ActionBounds b = action_bounds(as_vector(mom), tip_to_target, moment_step_max, moment_limit);
            return py::make_tuple(b.lower, b.upper);
        },
        py::arg("moments"), py::arg("tip_to_target"), py::arg("moment_step_max"),
        py::arg("moment_limit") = std::numeric_limits<double>::infinity(),
        "Action bounds (lower, upper) of method.md section 3, each of length n + 1.");

    py::class_<StepEvaluator>(m, "StepEvaluator", "Batch objective and constraints of one tracking step (SI units).")
        .def(py::init([](const ArcChain& chain, std::shared_ptr<Polyline> path, double gamma,
                         const std::string& base_motion) {
                 if (!path) throw py::type_error("path must be a Polyline");
                 if (!std::isfinite(gamma) || gamma < 0) throw py::value_error("gamma must be finite and >= 0");
                 return StepEvaluator(chain, std::move(path), gamma, parse_motion(base_motion));
             }),
             py::arg("chain"), py::arg("path"), py::arg("gamma") = 1.0, py::arg("base_motion") = "rail")
        .def_property_readonly("gamma", &StepEvaluator::gamma)
        .def_property_readonly("base_motion", [](const StepEvaluator& e) { return motion_name(e.base_motion()); })
        .def_property_readonly("n_actuators", [](const StepEvaluator& e) { return e.chain().n_sections(); })
        .def(
            "base_after",
            [](const StepEvaluator& e, const py::object& moments, double depth, const py::object& base, double heading,
               double dd, double target_arc) {
                const auto mom = checked_array(moments, "moments", 1, e.chain().n_sections());
                StepState st{as_vector(mom), checked_scalar(depth, "depth"), checked_pose(base, heading)};
                const Pose p = advance_base(e.path(), st, checked_scalar(dd, "dd"), checked_scalar(target_arc, "target_arc"),
                                            e.base_motion());
                return py::make_tuple(p.point, p.heading);
            },
            py::arg("moments"), py::arg("depth"), py::arg("base"), py::arg("heading"), py::arg("dd"),
            py::arg("target_arc"), "Base point and heading after pushing by dd.")
        .def(
            "evaluate",
            [](const StepEvaluator& e, const py::object& moments, double depth, const py::object& base, double heading,
               double target_arc, const py::object& body_samples, const py::object& actions, int n_threads) {
                const int n = e.chain().n_sections();
                const auto mom = checked_array(moments, "moments", 1, n);
                const auto samples = checked_array(body_samples, "body_samples", 1);
                if (samples.size() < 1) throw py::value_error("body_samples must not be empty");
                const double len = e.chain().length();
                for (py::ssize_t i = 0; i < samples.size(); ++i) {
                    const double s = samples.data()[i];
                    if (!(s > 0.0 && s <= len * (1 + 1e-12)))
                        throw py::value_error("body_samples must lie in (0, catheter length]; body_samples[" +
                                              std::to_string(i) + "] = " + std::to_string(s));
                }
                const auto acts = checked_array(actions, "actions", 2, n + 1);
                if (n_threads < 1) throw py::value_error("n_threads must be >= 1");
                StepState st{as_vector(mom), checked_scalar(depth, "depth"), checked_pose(base, heading)};
                checked_scalar(target_arc, "target_arc");
                StepEvaluation r;
                {
                    // Safe: the evaluator and path are immutable, and the numpy
                    // buffers are owned by arrays held in this frame; the C++ work
                    // touches no Python object.
                    py::gil_scoped_release release;
                    r = e.evaluate(st, target_arc, as_vector(samples), as_matrix(acts), n_threads);
                }
                py::dict out;
                out["objective"] = std::move(r.objective);
                out["d_tip"] = std::move(r.tip_distance);
                out["d_body_mean"] = std::move(r.body_mean);
                out["d_body_max"] = std::move(r.body_max);
                return out;
            },
            py::arg("moments"), py::arg("depth"), py::arg("base"), py::arg("heading"), py::arg("target_arc"),
            py::arg("body_samples"), py::arg("actions"), py::arg("n_threads") = 1,
            "Evaluate K candidate actions (K, n + 1); returns a dict of (K,) arrays.");
}

}  // namespace catsim::bindings
