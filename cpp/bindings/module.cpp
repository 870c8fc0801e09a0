// catsim._core: the private extension. Thin bindings, one bind_<topic> per file;
// all input checks live in checks.hpp, the public API is the Python package.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace catsim::bindings {
void bind_arc_chain(py::module_& m);
void bind_centerline(py::module_& m);
void bind_step_evaluator(py::module_& m);
void bind_step_jacobian(py::module_& m);  // adds methods to bind_step_evaluator's classes
void bind_nlopt_slsqp(py::module_& m);    // adds StepLocalProblem.slsqp (after bind_step_jacobian)
}  // namespace catsim::bindings

PYBIND11_MODULE(_core, m) {
    m.doc() = "catsim numeric core (SI units). Private: use the catsim Python API.";
    catsim::bindings::bind_arc_chain(m);
    catsim::bindings::bind_centerline(m);
    catsim::bindings::bind_step_evaluator(m);
    catsim::bindings::bind_step_jacobian(m);
    catsim::bindings::bind_nlopt_slsqp(m);
}
