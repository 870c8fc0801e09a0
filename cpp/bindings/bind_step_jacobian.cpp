// StepEvaluator.evaluate_jacobian / StepEvaluator3.evaluate_jacobian: one
// action's values and exact gradients (catsim/step_jacobian.hpp). Added as
// methods of the classes bind_step_evaluator registers (call after it), so
// that file and evaluate() stay as they are.
#include <string>
#include <utility>

#include "catsim/step_jacobian.hpp"
#include "checks.hpp"

namespace catsim::bindings {

namespace {

py::array_t<double> jacobian_samples(const py::object& body_samples, double length) {
    const auto samples = checked_array(body_samples, "body_samples", 1);
    if (samples.size() < 1) throw py::value_error("body_samples must not be empty");
    for (py::ssize_t i = 0; i < samples.size(); ++i) {
        const double s = samples.data()[i];
        if (!(s > 0.0 && s <= length * (1 + 1e-12)))
            throw py::value_error("body_samples must lie in (0, catheter length]; body_samples[" + std::to_string(i) +
                                  "] = " + std::to_string(s));
    }
    return samples;
}

// moments + action must give a finite turning sum |M_i| l_i / EI.
void check_turning(const ArcChain& chain, const py::array_t<double>& moments, const py::array_t<double>& action) {
    double turning = 0.0;
    for (int i = 0; i < chain.n_sections(); ++i)
        turning += std::abs(moments.data()[i] + action.data()[i]) / chain.bending_stiffness() *
                   chain.section_lengths()[static_cast<std::size_t>(i)];
    if (!std::isfinite(turning))
        throw py::value_error("moments + action too large: the catheter's turning M l / EI is not finite");
}

py::dict jacobian_dict(StepJacobian r) {
    if (!(std::isfinite(r.objective) && std::isfinite(r.body_max) && r.objective_grad.allFinite() &&
          r.body_jac.allFinite()))
        throw py::value_error("the objective or its gradient is not finite: depth, base or action too large");
    py::dict out;
    out["objective"] = r.objective;
    out["d_tip"] = r.tip_distance;
    out["d_body_mean"] = r.body_mean;
    out["d_body_max"] = r.body_max;
    out["body_max_sample"] = static_cast<long long>(r.body_max_sample);
    out["body"] = std::move(r.body);
    out["objective_grad"] = std::move(r.objective_grad);
    out["d_tip_grad"] = std::move(r.tip_grad);
    out["d_body_mean_grad"] = std::move(r.body_mean_grad);
    out["d_body_max_grad"] = std::move(r.body_max_grad);
    out["body_jac"] = std::move(r.body_jac);
    return out;
}

constexpr const char* kDoc =
    "Values and exact gradients of one action (n_variables,): a dict with floats objective, d_tip, "
    "d_body_mean, d_body_max, body_max_sample (int), body (S,), the gradients objective_grad, d_tip_grad, "
    "d_body_mean_grad, d_body_max_grad (n_variables,) and body_jac (S, n_variables). SI units.";

}  // namespace

void bind_step_jacobian(py::module_& m) {
    auto planar = py::reinterpret_borrow<py::class_<StepEvaluator>>(m.attr("StepEvaluator"));
    planar.def(
        "evaluate_jacobian",
        [](const StepEvaluator& e, const py::object& moments, const py::object& depth, const py::object& base,
           const py::object& heading, const py::object& target, const py::object& body_samples,
           const py::object& action) {
            const int n = e.chain().n_sections();
            const auto mom = checked_array(moments, "moments", 1, n);
            const auto samples = jacobian_samples(body_samples, e.chain().length());
            const auto act = checked_array(action, "action", 1, n + 1);
            StepState st{as_vector(mom), checked_scalar(depth, "depth"), checked_pose(base, heading)};
            const double target_arc = checked_scalar(target, "target_arc");
            check_turning(e.chain(), mom, act);
            StepJacobian r;
            {
                // Safe: the evaluator and path are immutable; the buffers are
                // owned by arrays held in this frame; no Python object is touched.
                py::gil_scoped_release release;
                r = step_jacobian(e, st, target_arc, as_vector(samples), as_vector(act));
            }
            return jacobian_dict(std::move(r));
        },
        py::arg("moments"), py::arg("depth"), py::arg("base"), py::arg("heading"), py::arg("target_arc"),
        py::arg("body_samples"), py::arg("action"), kDoc);

    auto spatial = py::reinterpret_borrow<py::class_<StepEvaluator3>>(m.attr("StepEvaluator3"));
    spatial.def(
        "evaluate_jacobian",
        [](const StepEvaluator3& e, const py::object& moments, const py::object& depth, const py::object& roll_angle,
           const py::object& point, const py::object& frame, const py::object& target,
           const py::object& body_samples, const py::object& action) {
            const int n = e.chain().n_sections();
            const auto mom = checked_array(moments, "moments", 1, n);
            const auto samples = jacobian_samples(body_samples, e.chain().length());
            const auto act = checked_array(action, "action", 1, e.n_variables());
            StepState3 st{as_vector(mom), checked_scalar(depth, "depth"), checked_scalar(roll_angle, "roll_angle"),
                          checked_pose3(point, frame)};
            const double target_arc = checked_scalar(target, "target_arc");
            check_turning(e.chain(), mom, act);
            StepJacobian r;
            {
                // Safe: as the planar method above.
                py::gil_scoped_release release;
                r = step_jacobian(e, st, target_arc, as_vector(samples), as_vector(act));
            }
            return jacobian_dict(std::move(r));
        },
        py::arg("moments"), py::arg("depth"), py::arg("roll_angle"), py::arg("base_point"), py::arg("base_frame"),
        py::arg("target_arc"), py::arg("body_samples"), py::arg("action"), kDoc);
}

}  // namespace catsim::bindings
