// NLopt's SLSQP driven from C++ on a StepLocalProblem: no Python between NLopt and
// the core (issue 14, the step solver's last per-point overhead).
//
// Why a run-time loaded library: NLopt ships to Python users as the `nlopt` wheel,
// which has no headers or import library but exports NLopt's C API from its
// extension module. Loading those symbols (dlopen/dlsym) uses the very NLopt build
// the Python loop uses, so a compiled run and a Python-driven run of the same start
// give the same points, bit for bit, and the build needs nothing more. The few
// declarations below are NLopt's documented C API (nlopt.h, stable since 2.0).
#pragma once

#include <string>

#include <Eigen/Dense>

#include "catsim/step_jacobian.hpp"

namespace catsim {

// NLopt's C API: the subset the SLSQP run uses.
struct NloptApi {
    using Opt = void*;  // nlopt_opt
    using Func = double (*)(unsigned n, const double* x, double* grad, void* data);
    using MFunc = void (*)(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data);

    Opt (*create)(int algorithm, unsigned n) = nullptr;
    void (*destroy)(Opt) = nullptr;
    int (*set_lower_bounds)(Opt, const double*) = nullptr;
    int (*set_upper_bounds)(Opt, const double*) = nullptr;
    int (*set_min_objective)(Opt, Func, void*) = nullptr;
    int (*add_inequality_mconstraint)(Opt, unsigned m, MFunc, void*, const double* tol) = nullptr;
    int (*set_xtol_abs1)(Opt, double) = nullptr;
    int (*set_ftol_rel)(Opt, double) = nullptr;
    int (*set_maxeval)(Opt, int) = nullptr;
    int (*force_stop)(Opt) = nullptr;
    int (*optimize)(Opt, double* x, double* opt_f) = nullptr;
    void (*version)(int* major, int* minor, int* bugfix) = nullptr;
};

// NLopt's algorithm and result codes used here (nlopt.h).
constexpr int kNloptLdSlsqp = 40;
constexpr int kNloptInvalidArgs = -2;
constexpr int kNloptOutOfMemory = -3;

// The NLopt C library in a shared object already built (the `nlopt` wheel's
// extension module, or a libnlopt.so). Throws std::runtime_error naming the file
// and the missing symbol.
class NloptLibrary {
public:
    explicit NloptLibrary(const std::string& path);
    ~NloptLibrary();
    NloptLibrary(const NloptLibrary&) = delete;
    NloptLibrary& operator=(const NloptLibrary&) = delete;

    const NloptApi& api() const { return api_; }
    const std::string& path() const { return path_; }
    std::string version() const;

private:
    std::string path_;
    void* handle_ = nullptr;
    NloptApi api_;
};

struct SlsqpRun {
    int code = 0;           // NLopt's result code (negative: NLopt ended with an error)
    Eigen::VectorXd x;      // the point NLopt returned (its best, when code >= 0)
};

// One LD_SLSQP run on `problem` from z0 (unit box [0, 1]^n), with the problem's
// objective and its current pieces (margin included) as one vector constraint,
// xtol_abs (every variable), ftol_rel and at most max_evaluations calls. Every
// point is an evaluation of `problem` (counted and ranked there). The same calls a
// Python loop makes through NLopt's own wrapper: set_lower/upper_bounds(0, 1),
// set_min_objective, add_inequality_mconstraint(tol 0), set_xtol_abs(x),
// set_ftol_rel, set_maxeval, optimize.
SlsqpRun run_slsqp(const NloptLibrary& nlopt, StepLocalProblem& problem, const Eigen::VectorXd& z0,
                   int max_evaluations, double xtol_abs, double ftol_rel);

}  // namespace catsim
