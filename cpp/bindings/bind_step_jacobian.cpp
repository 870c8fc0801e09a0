// StepEvaluator.evaluate_jacobian / StepEvaluator3.evaluate_jacobian: one
// action's values and exact gradients (catsim/step_jacobian.hpp). Added as
// methods of the classes bind_step_evaluator registers (call after it), so
// that file and evaluate() stay as they are.
#include <string>
#include <utility>
#include <vector>

#include "catsim/step_jacobian.hpp"
#include "checks.hpp"

#include <pybind11/stl.h>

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

// A float64 C-contiguous array of `size` entries that the callee writes into
// (NLopt's result and gradient buffers): checked, never copied.
double* out_buffer(const py::array& a, py::ssize_t size, const char* name) {
    if (!(a.dtype().kind() == 'f' && a.dtype().itemsize() == 8 && (a.flags() & py::array::c_style) &&
          a.writeable()))
        throw py::type_error(std::string(name) + " must be a writeable C-contiguous float64 array");
    if (a.size() != size)
        throw py::value_error(std::string(name) + " must have " + std::to_string(size) + " entries, got " +
                              std::to_string(a.size()));
    return static_cast<double*>(const_cast<void*>(a.data()));
}

const double* in_point(const StepLocalProblem& lp, const py::array& z) {
    if (!(z.dtype().kind() == 'f' && z.dtype().itemsize() == 8 && (z.flags() & py::array::c_style)))
        throw py::type_error("z must be a C-contiguous float64 array");
    if (z.size() != lp.n_variables())
        throw py::value_error("z must have " + std::to_string(lp.n_variables()) + " entries, got " +
                              std::to_string(z.size()));
    return static_cast<const double*>(z.data());
}

LocalOptions local_options(const py::object& length_scale, const py::object& tip_limit,
                           const py::object& body_limit, const py::object& margin, bool body_max) {
    LocalOptions o;
    o.length_scale = checked_scalar(length_scale, "length_scale");
    o.tip_limit = checked_scalar(tip_limit, "tip_limit");
    o.body_limit = checked_scalar(body_limit, "body_limit");
    o.margin = checked_scalar(margin, "margin");
    o.body_max = body_max;
    if (!(o.length_scale > 0.0)) throw py::value_error("length_scale must be > 0");
    return o;
}

// lower, span (n_variables) with span > 0 and the turning of the whole box finite.
std::pair<Eigen::VectorXd, Eigen::VectorXd> local_box(const ArcChain& chain, const py::array_t<double>& moments,
                                                      const py::object& lower, const py::object& span, int nv) {
    const auto lo = checked_array(lower, "lower", 1, nv);
    const auto sp = checked_array(span, "span", 1, nv);
    for (int i = 0; i < nv; ++i)
        if (!(sp.data()[i] > 0.0)) throw py::value_error("span must be > 0 in every variable");
    // The corner of the box farthest from zero bounds every candidate's turning.
    Eigen::VectorXd far(nv);
    for (int i = 0; i < nv; ++i)
        far[i] = std::max(std::abs(lo.data()[i]), std::abs(lo.data()[i] + sp.data()[i]));
    double turning = 0.0;
    for (int i = 0; i < chain.n_sections(); ++i)
        turning += (std::abs(moments.data()[i]) + far[i]) / chain.bending_stiffness() *
                   chain.section_lengths()[static_cast<std::size_t>(i)];
    if (!std::isfinite(turning))
        throw py::value_error("moments + the action box too large: the catheter's turning M l / EI is not finite");
    return {as_vector(lo), as_vector(sp)};
}

constexpr const char* kLocalDoc =
    "The step as a local solver sees it (catsim/step_jacobian.hpp, StepLocalProblem): objective and "
    "constraint pieces with their gradients in the unit box z, x = lower + z span (SI action units), "
    "lengths times length_scale; NLopt-shaped callbacks objective(z, grad) and constraints(result, z, grad).";

}  // namespace

void bind_step_jacobian(py::module_& m) {
    py::class_<StepLocalProblem>(m, "StepLocalProblem", "One step's values and unit-box gradients (see local_problem).")
        .def_property_readonly("n_variables", &StepLocalProblem::n_variables)
        .def_property_readonly("n_pieces", &StepLocalProblem::n_pieces)
        .def_property_readonly("evaluations", &StepLocalProblem::evaluations)
        .def_property_readonly(
            "body_limit", [](const StepLocalProblem& lp) { return lp.options().body_limit; },
            "The body threshold the pieces subtract (scaled units).")
        .def_property_readonly("active", [](const StepLocalProblem& lp) {
            std::vector<long long> out(lp.active().begin(), lp.active().end());
            return out;
        })
        .def(
            "set_active",
            [](StepLocalProblem& lp, const std::vector<long long>& samples) {
                lp.set_active(std::vector<Eigen::Index>(samples.begin(), samples.end()));
            },
            py::arg("samples"), "The body samples whose pieces the solver sees (sorted, unique).")
        .def(
            "at",
            [](StepLocalProblem& lp, const py::array& z) { return lp.at(in_point(lp, z)); }, py::arg("z"),
            "Evaluate z (unless it is the last point); False when z is not finite.")
        .def(
            "objective",
            [](StepLocalProblem& lp, const py::array& z, const py::array& grad) {
                const double* zz = in_point(lp, z);
                double* g = grad.size() ? out_buffer(grad, lp.n_variables(), "grad") : nullptr;
                return lp.objective(zz, g);
            },
            py::arg("z"), py::arg("grad"), "NLopt objective callback: the objective at z, its gradient into grad.")
        .def(
            "constraints",
            [](StepLocalProblem& lp, const py::array& result, const py::array& z, const py::array& grad) {
                const double* zz = in_point(lp, z);
                double* r = out_buffer(result, lp.n_pieces(), "result");
                double* g = grad.size() ? out_buffer(grad, static_cast<py::ssize_t>(lp.n_pieces()) * lp.n_variables(),
                                                     "grad")
                                        : nullptr;
                lp.pieces(zz, r, g);
            },
            py::arg("result"), py::arg("z"), py::arg("grad"),
            "NLopt constraint callback: the pieces at z into result, their gradients into grad.")
        .def_property_readonly("last_body",
                               [](const StepLocalProblem& lp) { return Eigen::VectorXd(lp.last_body()); },
                               "b_j * length_scale - body_limit at the last point (S,).")
        .def(
            "best",
            [](const StepLocalProblem& lp) -> py::object {
                if (!lp.has_best()) return py::none();
                return py::make_tuple(Eigen::VectorXd(lp.best_z()), lp.best_objective(), lp.best_violation(),
                                      Eigen::VectorXd(lp.best_constraints()));
            },
            "(z, objective, violation, constraints (2,)) of the best point by Deb's rules, or None.");

    auto planar_local = py::reinterpret_borrow<py::class_<StepEvaluator>>(m.attr("StepEvaluator"));
    planar_local.def(
        "local_problem",
        [](const StepEvaluator& e, const py::object& moments, const py::object& depth, const py::object& base,
           const py::object& heading, const py::object& target, const py::object& body_samples,
           const py::object& lower, const py::object& span, const py::object& length_scale,
           const py::object& tip_limit, const py::object& body_limit, const py::object& margin, bool body_max) {
            const int n = e.chain().n_sections();
            const auto mom = checked_array(moments, "moments", 1, n);
            const auto samples = jacobian_samples(body_samples, e.chain().length());
            auto box = local_box(e.chain(), mom, lower, span, n + 1);
            StepState st{as_vector(mom), checked_scalar(depth, "depth"), checked_pose(base, heading)};
            const double target_arc = checked_scalar(target, "target_arc");
            const Eigen::VectorXd sigma = as_vector(samples);
            const StepEvaluator* ev = &e;
            return StepLocalProblem(
                [ev, st, target_arc, sigma](const Eigen::VectorXd& a, StepJacobian& out) {
                    step_jacobian(*ev, st, target_arc, sigma, a, out);
                },
                std::move(box.first), std::move(box.second),
                local_options(length_scale, tip_limit, body_limit, margin, body_max), sigma.size());
        },
        py::arg("moments"), py::arg("depth"), py::arg("base"), py::arg("heading"), py::arg("target_arc"),
        py::arg("body_samples"), py::arg("lower"), py::arg("span"), py::arg("length_scale"), py::arg("tip_limit"),
        py::arg("body_limit"), py::arg("margin"), py::arg("body_max"), py::keep_alive<0, 1>(), kLocalDoc);

    auto spatial_local = py::reinterpret_borrow<py::class_<StepEvaluator3>>(m.attr("StepEvaluator3"));
    spatial_local.def(
        "local_problem",
        [](const StepEvaluator3& e, const py::object& moments, const py::object& depth, const py::object& roll_angle,
           const py::object& point, const py::object& frame, const py::object& target,
           const py::object& body_samples, const py::object& lower, const py::object& span,
           const py::object& length_scale, const py::object& tip_limit, const py::object& body_limit,
           const py::object& margin, bool body_max) {
            const int n = e.chain().n_sections();
            const auto mom = checked_array(moments, "moments", 1, n);
            const auto samples = jacobian_samples(body_samples, e.chain().length());
            auto box = local_box(e.chain(), mom, lower, span, e.n_variables());
            StepState3 st{as_vector(mom), checked_scalar(depth, "depth"), checked_scalar(roll_angle, "roll_angle"),
                          checked_pose3(point, frame)};
            const double target_arc = checked_scalar(target, "target_arc");
            const Eigen::VectorXd sigma = as_vector(samples);
            const StepEvaluator3* ev = &e;
            return StepLocalProblem(
                [ev, st, target_arc, sigma](const Eigen::VectorXd& a, StepJacobian& out) {
                    step_jacobian(*ev, st, target_arc, sigma, a, out);
                },
                std::move(box.first), std::move(box.second),
                local_options(length_scale, tip_limit, body_limit, margin, body_max), sigma.size());
        },
        py::arg("moments"), py::arg("depth"), py::arg("roll_angle"), py::arg("base_point"), py::arg("base_frame"),
        py::arg("target_arc"), py::arg("body_samples"), py::arg("lower"), py::arg("span"), py::arg("length_scale"),
        py::arg("tip_limit"), py::arg("body_limit"), py::arg("margin"), py::arg("body_max"), py::keep_alive<0, 1>(),
        kLocalDoc);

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
