#include <limits>
#include <memory>

#include "catsim/step_evaluator.hpp"
#include "catsim/step_evaluator3.hpp"
#include "checks.hpp"

namespace catsim::bindings {

namespace {
BaseMotion parse_motion(const py::handle& obj) {
    const std::string name = enum_name(obj, "base_motion", "'rail' or 'straight'");
    if (name == "rail") return BaseMotion::Rail;
    if (name == "straight") return BaseMotion::Straight;
    throw py::value_error("base_motion must be 'rail' or 'straight', got '" + name + "'");
}
// Every candidate's moments M_i + dM_i and its total turning sum |M_i| l_i / EI
// must be finite, or its shape is NaN: refused with the row named.
void check_candidate_moments(const ArcChain& chain, const py::array_t<double>& moments,
                             const py::array_t<double>& actions) {
    const int n = chain.n_sections();
    const auto A = as_matrix(actions);
    const double inv_ei = 1.0 / chain.bending_stiffness();
    for (Eigen::Index k = 0; k < A.rows(); ++k) {
        double turning = 0.0;
        for (int i = 0; i < n; ++i) {
            const double m = moments.data()[i] + A(k, i);
            turning += std::abs(m) * inv_ei * chain.section_lengths()[static_cast<std::size_t>(i)];
        }
        if (!std::isfinite(turning))
            throw py::value_error("moments + actions[" + std::to_string(k) +
                                  "] too large: the catheter's turning M l / EI is not finite");
    }
}

// body_samples: S >= 1 arc lengths in (0, catheter length].
py::array_t<double> checked_samples(const py::object& body_samples, double length) {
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

int checked_threads(const py::object& threads) {
    const long long thread_count = integer(threads, "n_threads");
    if (thread_count < 1) throw py::value_error("n_threads must be >= 1");
    return static_cast<int>(std::min<long long>(thread_count, 1 << 16));
}

py::dict evaluation_dict(StepEvaluation r) {
    for (Eigen::Index k = 0; k < r.objective.size(); ++k)
        if (!std::isfinite(r.objective[k]) || !std::isfinite(r.body_max[k]))
            throw py::value_error("the objective of candidate " + std::to_string(k) +
                                  " (actions row) is not finite: depth, base or actions too large");
    py::dict out;
    out["objective"] = std::move(r.objective);
    out["d_tip"] = std::move(r.tip_distance);
    out["d_body_mean"] = std::move(r.body_mean);
    out["d_body_max"] = std::move(r.body_max);
    if (r.wall_excess.size() > 0) {
        for (Eigen::Index k = 0; k < r.wall_excess.size(); ++k)
            if (!std::isfinite(r.wall_excess[k]))
                throw py::value_error("the wall excess of candidate " + std::to_string(k) +
                                      " (actions row) is not finite: depth, base or actions too large");
        out["wall_excess"] = std::move(r.wall_excess);
    }
    return out;
}

// wall_offset: None (no wall term) or catheter radius + margin in metres, finite and >= 0,
// on a path with radii.
template <class Evaluator>
void set_wall(Evaluator& e, const py::object& offset) {
    if (offset.is_none()) return;
    const double w = real_number(offset, "wall_offset");
    if (!std::isfinite(w) || w < 0)
        throw py::value_error("wall_offset must be finite and >= 0 (catheter radius + margin, m), got " +
                              std::to_string(w));
    if (!e.path().has_radii())
        throw py::value_error("wall_offset needs a path with radii (Polyline(..., radii=...))");
    e.set_wall_offset(w);
}

bool checked_bool(const py::handle& obj, const char* name) {
    static const py::object np_bool = py::module_::import("numpy").attr("bool_");
    if (!(PyBool_Check(obj.ptr()) || py::isinstance(obj, np_bool)))
        throw py::type_error("incompatible function arguments: " + std::string(name) + " must be a bool, got " +
                             type_name(obj));
    return obj.cast<bool>();
}

const char* motion_name(BaseMotion m) { return m == BaseMotion::Rail ? "rail" : "straight"; }
}  // namespace

void bind_step_evaluator(py::module_& m) {
    m.def(
        "action_bounds",
        [](const py::object& moments, const py::object& tip_distance, const py::object& step_max,
           const py::object& limit, const py::object& roll_limit) {
            const auto mom = checked_array(moments, "moments", 1);
            const double tip_to_target = checked_scalar(tip_distance, "tip_to_target");
            if (tip_to_target < 0) throw py::value_error("tip_to_target must be >= 0");
            const double moment_step_max = checked_scalar(step_max, "moment_step_max", true);
            const double moment_limit = real_number(limit, "moment_limit");
            if (std::isnan(moment_limit) || !(moment_limit > 0))
                throw py::value_error("moment_limit must be positive (inf for no limit)");
            double roll_step_max = std::numeric_limits<double>::infinity();  // no roll variable
            if (!roll_limit.is_none()) {
                roll_step_max = checked_scalar(roll_limit, "roll_step_max");
                if (roll_step_max < 0) throw py::value_error("roll_step_max must be >= 0 (rad), got " +
                                                             std::to_string(roll_step_max));
            }
            const ActionBounds b =
                action_bounds3(as_vector(mom), tip_to_target, moment_step_max, moment_limit, roll_step_max);
            if (!(b.lower.allFinite() && b.upper.allFinite()))
                throw py::value_error("moments, tip_to_target or moment_step_max too large: the bounds are not finite");
            return py::make_tuple(b.lower, b.upper);
        },
        py::arg("moments"), py::arg("tip_to_target"), py::arg("moment_step_max"),
        py::arg("moment_limit") = std::numeric_limits<double>::infinity(), py::arg("roll_step_max") = py::none(),
        "Action bounds (lower, upper) of method.md section 3, each of length n + 1 (n + 2 with roll_step_max).");

    py::class_<StepEvaluator>(m, "StepEvaluator", "Batch objective and constraints of one tracking step (SI units).")
        .def(py::init([](const ArcChain& chain, std::shared_ptr<Polyline> path, const py::object& weight,
                         const py::object& base_motion, const py::object& wall_offset) {
                 if (!path) throw py::type_error("path must be a Polyline");
                 const double gamma = real_number(weight, "gamma");
                 if (!std::isfinite(gamma) || gamma < 0) throw py::value_error("gamma must be finite and >= 0");
                 StepEvaluator e(chain, std::move(path), gamma, parse_motion(base_motion));
                 set_wall(e, wall_offset);
                 return e;
             }),
             py::arg("chain"), py::arg("path"), py::arg("gamma") = 1.0, py::arg("base_motion") = "rail",
             py::arg("wall_offset") = py::none())
        .def_property_readonly("wall_offset",
                               [](const StepEvaluator& e) -> py::object {
                                   return e.has_wall() ? py::object(py::float_(e.wall_offset())) : py::object(py::none());
                               })
        .def_property_readonly("gamma", &StepEvaluator::gamma)
        .def_property_readonly("base_motion", [](const StepEvaluator& e) { return motion_name(e.base_motion()); })
        .def_property_readonly("n_actuators", [](const StepEvaluator& e) { return e.chain().n_sections(); })
        .def(
            "base_after",
            [](const StepEvaluator& e, const py::object& moments, const py::object& depth, const py::object& base,
               const py::object& heading, const py::object& dd, const py::object& target_arc) {
                const auto mom = checked_array(moments, "moments", 1, e.chain().n_sections());
                StepState st{as_vector(mom), checked_scalar(depth, "depth"), checked_pose(base, heading)};
                const Pose p = advance_base(e.path(), st, checked_scalar(dd, "dd"), checked_scalar(target_arc, "target_arc"),
                                            e.base_motion());
                if (!(p.point.allFinite() && std::isfinite(p.heading)))
                    throw py::value_error("depth, base or dd too large: the base pose is not finite");
                return py::make_tuple(p.point, p.heading);
            },
            py::arg("moments"), py::arg("depth"), py::arg("base"), py::arg("heading"), py::arg("dd"),
            py::arg("target_arc"), "Base point and heading after pushing by dd.")
        .def(
            "evaluate",
            [](const StepEvaluator& e, const py::object& moments, const py::object& depth, const py::object& base,
               const py::object& heading, const py::object& target, const py::object& body_samples,
               const py::object& actions, const py::object& threads) {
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
                const long long thread_count = integer(threads, "n_threads");
                if (thread_count < 1) throw py::value_error("n_threads must be >= 1");
                const int n_threads = static_cast<int>(std::min<long long>(thread_count, 1 << 16));
                StepState st{as_vector(mom), checked_scalar(depth, "depth"), checked_pose(base, heading)};
                const double target_arc = checked_scalar(target, "target_arc");
                check_candidate_moments(e.chain(), mom, acts);
                StepEvaluation r;
                {
                    // Safe: the evaluator and path are immutable, and the numpy
                    // buffers are owned by arrays held in this frame; the C++ work
                    // touches no Python object.
                    py::gil_scoped_release release;
                    r = e.evaluate(st, target_arc, as_vector(samples), as_matrix(acts), n_threads);
                }
                return evaluation_dict(std::move(r));
            },
            py::arg("moments"), py::arg("depth"), py::arg("base"), py::arg("heading"), py::arg("target_arc"),
            py::arg("body_samples"), py::arg("actions"), py::arg("n_threads") = 1,
            "Evaluate K candidate actions (K, n + 1); returns a dict of (K,) arrays.");

    py::class_<StepEvaluator3>(m, "StepEvaluator3",
                               "Batch objective and constraints of one 3D tracking step (SI units, rad).")
        .def(py::init([](const ArcChain& chain, std::shared_ptr<Polyline3> path, const py::object& weight,
                         const py::object& base_motion, const py::object& roll, const py::object& wall_offset) {
                 if (!path) throw py::type_error("path must be a Polyline3");
                 const double gamma = real_number(weight, "gamma");
                 if (!std::isfinite(gamma) || gamma < 0) throw py::value_error("gamma must be finite and >= 0");
                 StepEvaluator3 e(chain, std::move(path), gamma, parse_motion(base_motion), checked_bool(roll, "roll"));
                 set_wall(e, wall_offset);
                 return e;
             }),
             py::arg("chain"), py::arg("path"), py::arg("gamma") = 1.0, py::arg("base_motion") = "rail",
             py::arg("roll") = false, py::arg("wall_offset") = py::none())
        .def_property_readonly("wall_offset",
                               [](const StepEvaluator3& e) -> py::object {
                                   return e.has_wall() ? py::object(py::float_(e.wall_offset())) : py::object(py::none());
                               })
        .def_property_readonly("gamma", &StepEvaluator3::gamma)
        .def_property_readonly("base_motion", [](const StepEvaluator3& e) { return motion_name(e.base_motion()); })
        .def_property_readonly("n_actuators", [](const StepEvaluator3& e) { return e.chain().n_sections(); })
        .def_property_readonly("n_variables", &StepEvaluator3::n_variables)
        .def_property_readonly("roll", &StepEvaluator3::roll)
        .def(
            "base_after",
            [](const StepEvaluator3& e, const py::object& moments, const py::object& depth,
               const py::object& roll_angle, const py::object& point, const py::object& frame, const py::object& dd,
               const py::object& droll, const py::object& target_arc) {
                const auto mom = checked_array(moments, "moments", 1, e.chain().n_sections());
                StepState3 st{as_vector(mom), checked_scalar(depth, "depth"), checked_scalar(roll_angle, "roll_angle"),
                              checked_pose3(point, frame)};
                const double d_roll = checked_scalar(droll, "droll");
                if (!e.roll() && d_roll != 0.0)
                    throw py::value_error("droll must be 0 for an evaluator without roll (roll=False), got " +
                                          std::to_string(d_roll));
                const Pose3 p = advance_base3(e.path(), st, checked_scalar(dd, "dd"), d_roll,
                                              checked_scalar(target_arc, "target_arc"), e.base_motion());
                if (!(p.point.allFinite() && p.frame.allFinite()))
                    throw py::value_error("depth, base_point or dd too large: the base pose is not finite");
                return py::make_tuple(Eigen::Vector3d(p.point), frame_array(p.frame));
            },
            py::arg("moments"), py::arg("depth"), py::arg("roll_angle"), py::arg("base_point"),
            py::arg("base_frame"), py::arg("dd"), py::arg("droll"), py::arg("target_arc"),
            "Base point (3,) and frame (3, 3) after pushing by dd and rolling by droll.")
        .def(
            "evaluate",
            [](const StepEvaluator3& e, const py::object& moments, const py::object& depth,
               const py::object& roll_angle, const py::object& point, const py::object& frame,
               const py::object& target, const py::object& body_samples, const py::object& actions,
               const py::object& threads) {
                const int n = e.chain().n_sections();
                const auto mom = checked_array(moments, "moments", 1, n);
                const auto samples = checked_samples(body_samples, e.chain().length());
                const auto acts = checked_array(actions, "actions", 2, e.n_variables());
                const int n_threads = checked_threads(threads);
                StepState3 st{as_vector(mom), checked_scalar(depth, "depth"), checked_scalar(roll_angle, "roll_angle"),
                              checked_pose3(point, frame)};
                const double target_arc = checked_scalar(target, "target_arc");
                check_candidate_moments(e.chain(), mom, acts);
                StepEvaluation r;
                {
                    // Safe: the evaluator and its path are immutable and shared by
                    // pointer (kept alive by `e`); the numpy buffers are owned by
                    // arrays held in this frame; the C++ work touches no Python object.
                    py::gil_scoped_release release;
                    r = e.evaluate(st, target_arc, as_vector(samples), as_matrix(acts), n_threads);
                }
                return evaluation_dict(std::move(r));
            },
            py::arg("moments"), py::arg("depth"), py::arg("roll_angle"), py::arg("base_point"),
            py::arg("base_frame"), py::arg("target_arc"), py::arg("body_samples"), py::arg("actions"),
            py::arg("n_threads") = 1,
            "Evaluate K candidate actions (K, n_variables): dM_1..dM_n, dd[, droll]; returns a dict of (K,) arrays.");
}

}  // namespace catsim::bindings
