// Input checks at the binding boundary. The core trusts its inputs; everything
// arriving from Python is checked here so that bad input becomes a TypeError or
// ValueError that names the argument, never a crash or a silent cast.
#pragma once

#include <pybind11/eigen.h>
#include <Eigen/LU>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "catsim/types.hpp"

namespace catsim::bindings {

namespace py = pybind11;

inline std::string shape_string(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) {
        if (i) s += ", ";
        s += std::to_string(a.shape(i));
    }
    return s + (a.ndim() == 1 ? ",)" : ")");
}

// A float64 array of the given rank; cols >= 0 also fixes the column count.
// Returns a C-contiguous array: a non-contiguous input is rejected rather than
// silently copied, so the hot path never copies behind the caller's back.
inline py::array_t<double> checked_array(const py::handle& obj, const char* name, int ndim, py::ssize_t cols = -1,
                                         py::ssize_t rows = -1) {
    if (!py::isinstance<py::array>(obj))
        throw py::type_error(std::string(name) + " must be a numpy.ndarray of float64, got " +
                             std::string(py::str(py::type::of(obj).attr("__name__"))));
    auto arr = py::reinterpret_borrow<py::array>(obj);
    // Compare by kind and size, not identity: unpickled arrays carry their own dtype objects.
    const py::dtype dt = arr.dtype();
    const std::uint16_t probe = 1;
    const char native_order = *reinterpret_cast<const unsigned char*>(&probe) == 1 ? '<' : '>';
    const bool native = dt.byteorder() == '=' || dt.byteorder() == native_order;
    if (!(dt.kind() == 'f' && dt.itemsize() == 8 && native))
        throw py::type_error(std::string(name) + " must have dtype float64, got " +
                             std::string(py::str(arr.dtype())));
    if (arr.ndim() != ndim)
        throw py::value_error(std::string(name) + " must be " + std::to_string(ndim) + "-dimensional, got shape " +
                              shape_string(arr));
    if (cols >= 0 && arr.shape(ndim - 1) != cols)
        throw py::value_error(std::string(name) + " must have " + std::to_string(cols) +
                              (ndim == 1 ? " entries" : " columns") + ", got shape " + shape_string(arr));
    if (rows >= 0 && ndim == 2 && arr.shape(0) < rows)
        throw py::value_error(std::string(name) + " must have at least " + std::to_string(rows) + " rows, got shape " +
                              shape_string(arr));
    if (!(arr.flags() & py::array::c_style))
        throw py::value_error(std::string(name) + " must be C-contiguous (use numpy.ascontiguousarray)");
    const auto* data = static_cast<const double*>(arr.data());
    for (py::ssize_t i = 0; i < arr.size(); ++i)
        if (!std::isfinite(data[i]))
            throw py::value_error(std::string(name) + " contains a non-finite value (NaN or inf) at flat index " +
                                  std::to_string(i));
    return py::array_t<double>(arr);
}

inline Eigen::Map<const RowMatrixXd> as_matrix(const py::array_t<double>& a) {
    return {a.data(), a.shape(0), a.ndim() == 2 ? a.shape(1) : 1};
}

inline Eigen::Map<const Eigen::VectorXd> as_vector(const py::array_t<double>& a) { return {a.data(), a.size()}; }

inline std::string type_name(const py::handle& obj) {
    return std::string(py::str(py::type::of(obj).attr("__name__")));
}

// A real number from Python: int or float (numpy's included), never bool,
// complex or str. The TypeError keeps pybind11's "incompatible function
// arguments" wording, which callers match, and names the argument.
inline double real_number(const py::handle& obj, const char* name) {
    static const py::object np_bool = py::module_::import("numpy").attr("bool_");
    static const py::object np_integer = py::module_::import("numpy").attr("integer");
    static const py::object np_floating = py::module_::import("numpy").attr("floating");
    const bool boolean = PyBool_Check(obj.ptr()) || py::isinstance(obj, np_bool);
    const bool real = PyFloat_Check(obj.ptr()) || PyLong_Check(obj.ptr()) || py::isinstance(obj, np_integer) ||
                      py::isinstance(obj, np_floating);
    if (boolean || !real)
        throw py::type_error("incompatible function arguments: " + std::string(name) +
                             " must be a real number (int or float), got " + type_name(obj));
    const double value = PyFloat_AsDouble(obj.ptr());
    if (value == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();  // an int beyond the float range
        throw py::value_error(std::string(name) + " must be finite, got an int too large for a float");
    }
    return value;
}

// An int from Python (numpy's included), never bool or float.
inline long long integer(const py::handle& obj, const char* name) {
    static const py::object np_integer = py::module_::import("numpy").attr("integer");
    if (PyBool_Check(obj.ptr()) || !(PyLong_Check(obj.ptr()) || py::isinstance(obj, np_integer)))
        throw py::type_error("incompatible function arguments: " + std::string(name) + " must be an int, got " +
                             type_name(obj));
    const long long value = PyLong_AsLongLong(py::int_(py::reinterpret_borrow<py::object>(obj)).ptr());
    if (value == -1 && PyErr_Occurred()) {
        PyErr_Clear();
        throw py::value_error(std::string(name) + " is out of range");
    }
    return value;
}

// An enum name from Python: a str (not bytes).
inline std::string enum_name(const py::handle& obj, const char* name, const char* choices) {
    if (!PyUnicode_Check(obj.ptr()))
        throw py::type_error(std::string(name) + " must be a str, " + choices + ", got " + type_name(obj));
    return obj.cast<std::string>();
}

inline double checked_scalar(double value, const char* name, bool positive = false) {
    if (!std::isfinite(value)) throw py::value_error(std::string(name) + " must be finite, got " + std::to_string(value));
    if (positive && !(value > 0.0))
        throw py::value_error(std::string(name) + " must be positive, got " + std::to_string(value));
    return value;
}

inline double checked_scalar(const py::handle& obj, const char* name, bool positive = false) {
    return checked_scalar(real_number(obj, name), name, positive);
}

inline Pose checked_pose(const py::handle& base, const py::handle& heading, const char* name = "base") {
    const auto b = checked_array(base, name, 1, 2);
    return {Vec2(b.data()[0], b.data()[1]), checked_scalar(heading, "heading")};
}

inline Vec3 checked_vec3(const py::handle& obj, const char* name) {
    const auto a = checked_array(obj, name, 1, 3);
    return {a.data()[0], a.data()[1], a.data()[2]};
}

// A frame: a (3, 3) rotation matrix whose columns are [e1 e2 t], orthonormal
// and right-handed to 1e-9 (a frame from the core round-trips).
inline Mat3 checked_frame(const py::handle& obj, const char* name) {
    const auto a = checked_array(obj, name, 2, 3);
    if (a.shape(0) != 3)
        throw py::value_error(std::string(name) + " must have shape (3, 3), got shape " + shape_string(a));
    Mat3 r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r(i, j) = a.data()[3 * i + j];
    const double off = (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff();
    if (!(off <= 1e-9))
        throw py::value_error(std::string(name) + " must be a rotation matrix (orthonormal columns e1, e2, t): "
                              "max |R^T R - I| = " + std::to_string(off));
    if (!(r.determinant() > 0))
        throw py::value_error(std::string(name) + " must be a rotation matrix: its determinant is negative "
                              "(a reflection; columns e1, e2, t must be right-handed)");
    return r;
}

inline Pose3 checked_pose3(const py::handle& point, const py::handle& frame, const char* point_name = "base_point",
                           const char* frame_name = "base_frame") {
    return {checked_vec3(point, point_name), checked_frame(frame, frame_name)};
}

// Frames as a (k, 3, 3) array, [j, row, column].
inline py::array_t<double> frames_array(const std::vector<Mat3>& frames) {
    py::array_t<double> out({static_cast<py::ssize_t>(frames.size()), py::ssize_t{3}, py::ssize_t{3}});
    double* d = out.mutable_data();
    for (std::size_t j = 0; j < frames.size(); ++j)
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) d[9 * j + 3 * static_cast<std::size_t>(r) + static_cast<std::size_t>(c)] = frames[j](r, c);
    return out;
}

inline py::array_t<double> frame_array(const Mat3& frame) {
    py::array_t<double> out({py::ssize_t{3}, py::ssize_t{3}});
    double* d = out.mutable_data();
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) d[3 * r + c] = frame(r, c);
    return out;
}

}  // namespace catsim::bindings
