// A minimal assertion harness: each test executable returns non-zero when any
// check failed, which is all ctest needs. No framework to fetch.
#pragma once

#include <cmath>
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace check {

inline int& failures() {
    static int n = 0;
    return n;
}
inline int& checks() {
    static int n = 0;
    return n;
}

inline void report(bool ok, const char* expr, const char* file, int line, const std::string& detail = "") {
    ++checks();
    if (!ok) {
        ++failures();
        std::fprintf(stderr, "%s:%d: check failed: %s %s\n", file, line, expr, detail.c_str());
    }
}

inline bool close(double a, double b, double rel, double abs_tol = 0.0) {
    return std::abs(a - b) <= abs_tol + rel * std::max(std::abs(a), std::abs(b));
}

struct Registry {
    std::vector<std::pair<std::string, std::function<void()>>> tests;
    static Registry& get() {
        static Registry r;
        return r;
    }
};

struct Register {
    Register(const char* name, std::function<void()> f) { Registry::get().tests.emplace_back(name, std::move(f)); }
};

inline int run_all() {
    for (auto& [name, f] : Registry::get().tests) {
        const int before = failures();
        const auto start = std::chrono::steady_clock::now();
        try {
            f();
        } catch (const std::exception& e) {
            ++failures();
            std::fprintf(stderr, "%s: unexpected exception: %s\n", name.c_str(), e.what());
        }
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::printf("[%s] %s (%.2f s)\n", failures() == before ? "PASS" : "FAIL", name.c_str(), seconds);
    }
    std::printf("%d checks, %d failed\n", checks(), failures());
    return failures() == 0 ? 0 : 1;
}

}  // namespace check

#define CHECK(expr) ::check::report(static_cast<bool>(expr), #expr, __FILE__, __LINE__)
// The operands are evaluated once; the message with their values is only built
// for a failure (building it for every passing check slows sanitizer runs down).
#define CHECK_CLOSE(a, b, rel)                                                                      \
    do {                                                                                            \
        const double a_ = (a), b_ = (b);                                                            \
        const bool ok_ = ::check::close(a_, b_, (rel), 1e-300);                                     \
        ::check::report(ok_, #a " ~ " #b, __FILE__, __LINE__,                                       \
                        ok_ ? std::string() : "(" + std::to_string(a_) + " vs " + std::to_string(b_) + ")"); \
    } while (0)
#define CHECK_NEAR(a, b, abs_tol)                                                                   \
    do {                                                                                            \
        const double a_ = (a), b_ = (b);                                                            \
        const bool ok_ = std::abs(a_ - b_) <= (abs_tol);                                            \
        ::check::report(ok_, #a " ~ " #b, __FILE__, __LINE__,                                       \
                        ok_ ? std::string() : "(" + std::to_string(a_) + " vs " + std::to_string(b_) + ")"); \
    } while (0)
#define CHECK_THROWS(stmt)                                                                          \
    do {                                                                                            \
        bool thrown_ = false;                                                                       \
        try {                                                                                       \
            stmt;                                                                                   \
        } catch (const std::exception&) {                                                           \
            thrown_ = true;                                                                         \
        }                                                                                           \
        ::check::report(thrown_, "throws: " #stmt, __FILE__, __LINE__);                             \
    } while (0)
#define TEST(name)                                                  \
    static void name();                                             \
    static ::check::Register register_##name(#name, name);          \
    static void name()
#define TEST_MAIN() \
    int main() { return ::check::run_all(); }
