// NloptLibrary and StepLocalProblem.slsqp: NLopt's SLSQP run from C++ on a step's
// local problem (catsim/nlopt_slsqp.hpp). Adds a method to the class
// bind_step_jacobian registers (call after it).
#include <string>

#include "catsim/nlopt_slsqp.hpp"
#include "checks.hpp"

namespace catsim::bindings {

void bind_nlopt_slsqp(py::module_& m) {
    py::class_<NloptLibrary>(m, "NloptLibrary",
                             "NLopt's C API loaded from a shared object (the nlopt wheel's extension module).")
        .def(py::init([](const py::object& path) {
                 if (!PyUnicode_Check(path.ptr()))
                     throw py::type_error("path must be a str, got " + type_name(path));
                 try {
                     return std::make_unique<NloptLibrary>(path.cast<std::string>());
                 } catch (const std::runtime_error& e) {
                     throw py::value_error(e.what());
                 }
             }),
             py::arg("path"))
        .def_property_readonly("path", &NloptLibrary::path)
        .def_property_readonly("version", &NloptLibrary::version, "NLopt's version, major.minor.bugfix.");

    auto local = py::reinterpret_borrow<py::class_<StepLocalProblem>>(m.attr("StepLocalProblem"));
    local.def(
        "slsqp",
        [](StepLocalProblem& lp, const NloptLibrary& nlopt, const py::object& z0, const py::object& max_evaluations,
           const py::object& x_tolerance, const py::object& function_tolerance) {
            const auto z = checked_array(z0, "z0", 1, lp.n_variables());
            const long long cap = integer(max_evaluations, "max_evaluations");
            if (cap < 1 || cap > 1000000000LL)
                throw py::value_error("max_evaluations must lie in [1, 1e9], got " + std::to_string(cap));
            const double xtol = checked_scalar(x_tolerance, "x_tolerance");
            const double ftol = checked_scalar(function_tolerance, "function_tolerance");
            if (xtol < 0.0 || ftol < 0.0) throw py::value_error("the tolerances must be >= 0");
            SlsqpRun run;
            {
                // Safe: NLopt and the core touch only C++ objects (the problem, the
                // library, the copy of z0), which this call's arguments keep alive, and
                // no Python object. A local problem belongs to one step of one
                // optimiser call (catsim never shares one between threads); like any
                // mutable core object it must not be used from two threads at once.
                py::gil_scoped_release release;
                run = run_slsqp(nlopt, lp, as_vector(z), static_cast<int>(cap), xtol, ftol);
            }
            return py::make_tuple(run.code, std::move(run.x));
        },
        py::arg("nlopt"), py::arg("z0"), py::arg("max_evaluations"), py::arg("x_tolerance"),
        py::arg("function_tolerance"),
        "One NLopt LD_SLSQP run from z0 in the unit box with this problem's objective and current pieces: "
        "(NLopt's result code, the point it returned). The same run as NLopt's Python wrapper with "
        "set_xtol_abs(x_tolerance), set_ftol_rel(function_tolerance), set_maxeval(max_evaluations).");
}

}  // namespace catsim::bindings
