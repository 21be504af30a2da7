// The free space of a planning query: C++ port of ompl_social.planning.validity.FreeSpace.
//
// Same arithmetic as the Python (is_valid, clearance, segment_valid), operation for
// operation, so both backends give the same answers. The clearance grid is read in place
// from the numpy array it was built in (no copy).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include <nanobind/ndarray.h>

#include "pymath.hpp"

namespace osn {

namespace nb = nanobind;

using DArray = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using IArray = nb::ndarray<const int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

// validity.HALF_DIAGONAL
constexpr double kHalfDiagonal = 0.7072;

inline double seg_point_dist(double x1, double y1, double x2, double y2, double px, double py) {
    const double dx = x2 - x1;
    const double dy = y2 - y1;
    const double den = dx * dx + dy * dy;
    if (den == 0.0) return py_hypot(px - x1, py - y1);
    double t = ((px - x1) * dx + (py - y1) * dy) / den;
    if (t < 0.0) t = 0.0;
    else if (t > 1.0) t = 1.0;
    return py_hypot(px - x1 - t * dx, py - y1 - t * dy);
}

inline double seg_seg_dist(double ax, double ay, double bx, double by, double cx, double cy,
                           double dx, double dy) {
    const double d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    const double d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax);
    const double d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx);
    const double d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx);
    if (((d1 > 0 && 0 > d2) || (d1 < 0 && 0 < d2)) && ((d3 > 0 && 0 > d4) || (d3 < 0 && 0 < d4)))
        return 0.0;
    return std::min({seg_point_dist(ax, ay, bx, by, cx, cy), seg_point_dist(ax, ay, bx, by, dx, dy),
                     seg_point_dist(cx, cy, dx, dy, ax, ay), seg_point_dist(cx, cy, dx, dy, bx, by)});
}

// Forbidden discs (x, y, R), polygons as edge lists (grown by `grow`), the map box and the
// clearance grid of FreeSpace.build.
class FreeSpace {
public:
    FreeSpace(double xmin, double ymin, double xmax, double ymax, double robot_radius,
              DArray discs, DArray edges, IArray poly_start, DArray poly_box, DArray poly_grow,
              DArray clear, double clear_res, int64_t nx, int64_t ny)
        : xmin_(xmin), ymin_(ymin), xmax_(xmax), ymax_(ymax), rr_(robot_radius),
          discs_(discs.data(), discs.data() + discs.shape(0)),
          edges_(edges.data(), edges.data() + edges.shape(0)),
          poly_start_(poly_start.data(), poly_start.data() + poly_start.shape(0)),
          poly_box_(poly_box.data(), poly_box.data() + poly_box.shape(0)),
          poly_grow_(poly_grow.data(), poly_grow.data() + poly_grow.shape(0)),
          clear_arr_(clear), clear_(clear.data()), h_(clear_res), nx_(nx), ny_(ny) {
        if (discs.shape(0) % 3 || edges.shape(0) % 4 || poly_box.shape(0) != 4 * poly_grow.shape(0)
            || poly_start.shape(0) != poly_grow.shape(0) + 1
            || clear.shape(0) != static_cast<size_t>(nx * ny))
            throw std::invalid_argument("FreeSpace: inconsistent array sizes");
    }

    // FreeSpace.clearance: exact signed clearance of the robot centre.
    double clearance(double x, double y) const {
        const double rr = rr_;
        double c = std::min({x - xmin_ - rr, xmax_ - rr - x, y - ymin_ - rr, ymax_ - rr - y});
        const size_t nd = discs_.size();
        for (size_t i = 0; i < nd; i += 3) {
            const double d = py_hypot(x - discs_[i], y - discs_[i + 1]) - discs_[i + 2];
            if (d < c) c = d;
        }
        const size_t np = poly_grow_.size();
        for (size_t p = 0; p < np; ++p) {
            const double d = poly_signed_distance(p, x, y) - poly_grow_[p];
            if (d < c) c = d;
        }
        return c;
    }

    // FreeSpace.is_valid: clearance-grid fast path, exact geometry otherwise.
    bool is_valid(double x, double y) const {
        const double h = h_;
        const double fx = (x - xmin_) / h;
        const double fy = (y - ymin_) / h;
        // Python's 0 <= int(f) < n  <=>  -1 < f < n
        if (fx > -1.0 && fx < static_cast<double>(nx_) && fy > -1.0 && fy < static_cast<double>(ny_)) {
            const double c = clear_[static_cast<int64_t>(fy) * nx_ + static_cast<int64_t>(fx)];
            const double hd = kHalfDiagonal * h;
            if (c > hd) return true;
            if (c < -hd) return false;
        }
        return clearance(x, y) >= 0.0;
    }

    // FreeSpace.segment_valid: exact check of the straight motion for the robot disc.
    bool segment_valid(double x1, double y1, double x2, double y2) const {
        const double dx = x2 - x1;
        const double dy = y2 - y1;
        const double half = 0.5 * std::sqrt(dx * dx + dy * dy);
        const double h = h_;
        const double fx = (x1 + 0.5 * dx - xmin_) / h;
        const double fy = (y1 + 0.5 * dy - ymin_) / h;
        if (fx > -1.0 && fx < static_cast<double>(nx_) && fy > -1.0 && fy < static_cast<double>(ny_)) {
            const double c = clear_[static_cast<int64_t>(fy) * nx_ + static_cast<int64_t>(fx)];
            if (c - kHalfDiagonal * h >= half) return true;
        }
        if (!(is_valid(x1, y1) && is_valid(x2, y2))) return false;
        const double lo_x = std::min(x1, x2), hi_x = std::max(x1, x2);
        const double lo_y = std::min(y1, y2), hi_y = std::max(y1, y2);
        const size_t nd = discs_.size();
        for (size_t i = 0; i < nd; i += 3) {
            const double cx = discs_[i], cy = discs_[i + 1], r = discs_[i + 2];
            if (cx < lo_x - r || cx > hi_x + r || cy < lo_y - r || cy > hi_y + r) continue;
            if (seg_point_dist(x1, y1, x2, y2, cx, cy) < r) return false;
        }
        const size_t np = poly_grow_.size();
        for (size_t p = 0; p < np; ++p) {
            const double grow = poly_grow_[p];
            const double *b = &poly_box_[4 * p];
            if (hi_x < b[0] - grow || lo_x > b[2] + grow || hi_y < b[1] - grow || lo_y > b[3] + grow)
                continue;
            for (int64_t e = poly_start_[p]; e < poly_start_[p + 1]; ++e) {
                const double *q = &edges_[4 * e];
                if (seg_seg_dist(x1, y1, x2, y2, q[0], q[1], q[2], q[3]) < grow) return false;
            }
        }
        return true;
    }

    // The largest fraction t (a multiple of 1 / n, n steps of at most `step` m) such that
    // the motion's prefix up to t is valid; 1 when the whole motion is.
    double last_valid_fraction(double x1, double y1, double x2, double y2, double step) const {
        const double len = py_hypot(x2 - x1, y2 - y1);
        const int64_t n = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(len / step)));
        if (!is_valid(x1, y1)) return 0.0;
        double t0 = 0.0, px = x1, py = y1;
        for (int64_t i = 1; i <= n; ++i) {
            const double t = static_cast<double>(i) / static_cast<double>(n);
            const double qx = x1 + t * (x2 - x1), qy = y1 + t * (y2 - y1);
            if (!segment_valid(px, py, qx, qy)) return t0;
            t0 = t;
            px = qx;
            py = qy;
        }
        return 1.0;
    }

private:
    // validity.poly_signed_distance (< 0 inside; even-odd rule)
    double poly_signed_distance(size_t p, double x, double y) const {
        double d = INFINITY;
        bool inside = false;
        for (int64_t e = poly_start_[p]; e < poly_start_[p + 1]; ++e) {
            const double ax = edges_[4 * e], ay = edges_[4 * e + 1];
            const double bx = edges_[4 * e + 2], by = edges_[4 * e + 3];
            const double s = seg_point_dist(ax, ay, bx, by, x, y);
            if (s < d) d = s;
            if ((ay > y) != (by > y) && x < ax + (y - ay) * (bx - ax) / (by - ay)) inside = !inside;
        }
        return inside ? -d : d;
    }

    double xmin_, ymin_, xmax_, ymax_, rr_;
    std::vector<double> discs_, edges_;
    std::vector<int64_t> poly_start_;
    std::vector<double> poly_box_, poly_grow_;
    DArray clear_arr_;  // keeps the numpy clearance grid alive
    const double *clear_;
    double h_;
    int64_t nx_, ny_;
};

// validity._disc_clearance_grid: min(cap, min_j |c - d_j| - R_j) at the cell centres
// (xmin + h (i + 0.5), ymin + h (j + 0.5)), row-major. Each disc visits only the cells within
// cap + R of it (the others keep cap, as in the Python); std::hypot is the libm function
// numpy's hypot calls, so the values are the Python's bit for bit.
inline std::vector<double> disc_clearance_grid(const double *discs, size_t n, double xmin,
                                               double ymin, double h, int64_t nx, int64_t ny,
                                               double cap) {
    std::vector<double> out(static_cast<size_t>(nx * ny), cap);
    std::vector<double> cx(static_cast<size_t>(nx)), cy(static_cast<size_t>(ny));
    for (int64_t i = 0; i < nx; ++i) cx[i] = xmin + h * (static_cast<double>(i) + 0.5);
    for (int64_t j = 0; j < ny; ++j) cy[j] = ymin + h * (static_cast<double>(j) + 0.5);
    for (size_t k = 0; k < n; ++k) {
        const double x = discs[3 * k], y = discs[3 * k + 1], r = discs[3 * k + 2];
        const double reach = cap + r + h;
        const int64_t i0 = std::max<int64_t>(0, static_cast<int64_t>(std::floor((x - reach - xmin) / h)));
        const int64_t i1 = std::min<int64_t>(nx - 1, static_cast<int64_t>(std::ceil((x + reach - xmin) / h)));
        const int64_t j0 = std::max<int64_t>(0, static_cast<int64_t>(std::floor((y - reach - ymin) / h)));
        const int64_t j1 = std::min<int64_t>(ny - 1, static_cast<int64_t>(std::ceil((y + reach - ymin) / h)));
        for (int64_t j = j0; j <= j1; ++j) {
            double *row = &out[static_cast<size_t>(j * nx)];
            const double dy = cy[j] - y;
            for (int64_t i = i0; i <= i1; ++i) {
                const double d = std::hypot(cx[i] - x, dy) - r;
                if (d < row[i]) row[i] = d;
            }
        }
    }
    return out;
}

}  // namespace osn
