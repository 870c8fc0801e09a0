#include "catsim/nlopt_slsqp.hpp"

#include <exception>
#include <stdexcept>
#include <vector>

#if defined(_WIN32)
#define CATSIM_NO_DLOPEN 1
#else
#include <dlfcn.h>
#endif

namespace catsim {

namespace {

#ifndef CATSIM_NO_DLOPEN
template <class F>
void bind_symbol(void* handle, const std::string& path, const char* name, F& out) {
    void* p = dlsym(handle, name);
    if (p == nullptr)
        throw std::runtime_error(path + ": no symbol " + name + " (not an NLopt library, or one older than 2.0)");
    // POSIX guarantees a data pointer from dlsym converts to a function pointer.
    out = reinterpret_cast<F>(p);
}
#endif

// What the callbacks need: the problem, and an exception to carry across NLopt's C
// frames (a C++ exception must not unwind through them).
struct RunContext {
    StepLocalProblem* problem;
    const NloptApi* api;
    NloptApi::Opt opt;
    std::exception_ptr error;
};

double objective_callback(unsigned, const double* z, double* grad, void* data) {
    auto* ctx = static_cast<RunContext*>(data);
    try {
        return ctx->problem->objective(z, grad);
    } catch (...) {
        ctx->error = std::current_exception();
        ctx->api->force_stop(ctx->opt);
        return kLocalHuge;
    }
}

void pieces_callback(unsigned m, double* result, unsigned n, const double* z, double* grad, void* data) {
    auto* ctx = static_cast<RunContext*>(data);
    try {
        ctx->problem->pieces(z, result, grad);
    } catch (...) {
        ctx->error = std::current_exception();
        ctx->api->force_stop(ctx->opt);
        std::fill(result, result + m, kLocalHuge);
        if (grad) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
    }
}

// Owns one nlopt_opt.
struct OptHandle {
    const NloptApi& api;
    NloptApi::Opt opt;
    ~OptHandle() {
        if (opt) api.destroy(opt);
    }
};

void check(int code, const char* what) {
    if (code < 0) throw std::runtime_error(std::string("NLopt refused ") + what + " (code " + std::to_string(code) + ")");
}

}  // namespace

NloptLibrary::NloptLibrary(const std::string& path) : path_(path) {
#ifdef CATSIM_NO_DLOPEN
    throw std::runtime_error("loading NLopt at run time is not supported on this platform");
#else
    handle_ = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle_ == nullptr) {
        const char* why = dlerror();
        throw std::runtime_error(path + ": cannot load (" + (why ? why : "unknown error") + ")");
    }
    try {
        bind_symbol(handle_, path, "nlopt_create", api_.create);
        bind_symbol(handle_, path, "nlopt_destroy", api_.destroy);
        bind_symbol(handle_, path, "nlopt_set_lower_bounds", api_.set_lower_bounds);
        bind_symbol(handle_, path, "nlopt_set_upper_bounds", api_.set_upper_bounds);
        bind_symbol(handle_, path, "nlopt_set_min_objective", api_.set_min_objective);
        bind_symbol(handle_, path, "nlopt_add_inequality_mconstraint", api_.add_inequality_mconstraint);
        bind_symbol(handle_, path, "nlopt_set_xtol_abs1", api_.set_xtol_abs1);
        bind_symbol(handle_, path, "nlopt_set_ftol_rel", api_.set_ftol_rel);
        bind_symbol(handle_, path, "nlopt_set_maxeval", api_.set_maxeval);
        bind_symbol(handle_, path, "nlopt_force_stop", api_.force_stop);
        bind_symbol(handle_, path, "nlopt_optimize", api_.optimize);
        bind_symbol(handle_, path, "nlopt_version", api_.version);
    } catch (...) {
        dlclose(handle_);
        handle_ = nullptr;
        throw;
    }
#endif
}

NloptLibrary::~NloptLibrary() {
#ifndef CATSIM_NO_DLOPEN
    if (handle_) dlclose(handle_);
#endif
}

std::string NloptLibrary::version() const {
    int major = 0, minor = 0, bugfix = 0;
    api_.version(&major, &minor, &bugfix);
    return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix);
}

SlsqpRun run_slsqp(const NloptLibrary& nlopt, StepLocalProblem& problem, const Eigen::VectorXd& z0,
                   int max_evaluations, double xtol_abs, double ftol_rel) {
    const NloptApi& api = nlopt.api();
    const int n = problem.n_variables();
    if (z0.size() != n) throw std::invalid_argument("z0 must have n_variables entries");
    if (max_evaluations < 1) throw std::invalid_argument("max_evaluations must be >= 1");
    OptHandle h{api, api.create(kNloptLdSlsqp, static_cast<unsigned>(n))};
    if (h.opt == nullptr) throw std::runtime_error("NLopt could not create an LD_SLSQP object");
    RunContext ctx{&problem, &api, h.opt, nullptr};
    const std::vector<double> zeros(static_cast<std::size_t>(n), 0.0), ones(static_cast<std::size_t>(n), 1.0);
    const int m = problem.n_pieces();
    const std::vector<double> tol(static_cast<std::size_t>(m), 0.0);
    check(api.set_lower_bounds(h.opt, zeros.data()), "the lower bounds");
    check(api.set_upper_bounds(h.opt, ones.data()), "the upper bounds");
    check(api.set_min_objective(h.opt, &objective_callback, &ctx), "the objective");
    check(api.add_inequality_mconstraint(h.opt, static_cast<unsigned>(m), &pieces_callback, &ctx, tol.data()),
          "the constraints");
    check(api.set_xtol_abs1(h.opt, xtol_abs), "the x tolerance");
    check(api.set_ftol_rel(h.opt, ftol_rel), "the f tolerance");
    check(api.set_maxeval(h.opt, max_evaluations), "the evaluation cap");
    SlsqpRun run;
    run.x = z0;
    double f = 0.0;
    run.code = api.optimize(h.opt, run.x.data(), &f);
    if (ctx.error) std::rethrow_exception(ctx.error);
    if (run.code == kNloptInvalidArgs || run.code == kNloptOutOfMemory)
        throw std::runtime_error("NLopt's SLSQP ended with code " + std::to_string(run.code));
    return run;
}

}  // namespace catsim
