// The VMD objective (paper eqs 20-24) in C++: a port of objectives/vmd.py.
//
// motionCost follows _batch_motion_cost_fn operation for operation (the same midpoint
// sums over the same padded tables, the same reverse-edge answers in RRT*'s call order)
// and falls back to the arithmetic of _edge_pair exactly where the Python does (an edge
// leaving the grid, a sum meeting an unfilled NaN cell of a lazy grid). The tables are the
// numpy arrays of CostGrid.native_tables, read in place; a lazy grid fills them from
// Python (the `fill` callable, with the GIL acquired), which is the only call into Python.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <tuple>
#include <utility>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <ompl/base/Goal.h>
#include <ompl/base/OptimizationObjective.h>
#include <ompl/base/samplers/InformedStateSampler.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>

#include "pymath.hpp"

namespace osn {

namespace nb = nanobind;
namespace ob = ompl::base;

using Table = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

inline const double *xy(const ob::State *s) {
    return s->as<ob::RealVectorStateSpace::StateType>()->values;
}

class VMDObjective : public ob::OptimizationObjective {
public:
    // bounds (x0, y0, xm, ym) and cell size of the grid; nx, ny its cells; a, bx, by the
    // padded tables ((ny + 1) x (nx + 1), row-major) of CostGrid.native_tables; spacing the
    // longest piece of the midpoint sums; kappa the admissible cost per metre; fill None or
    // a callable fill(x1, y1, x2, y2) making the box's cells known (LazyCostGrid.ensure).
    VMDObjective(const ob::SpaceInformationPtr &si, double x0, double y0, double xm, double ym,
                 double resolution, int64_t nx, int64_t ny, Table a, Table bx, Table by,
                 double spacing, double kappa, nb::object fill)
        : ob::OptimizationObjective(si), x0_(x0), y0_(y0), xm_(xm), ym_(ym),
          inv_(1.0 / resolution), nx_(nx), ny_(ny), stride_(nx + 1), ta_(a), tbx_(bx), tby_(by),
          a_(a.data()), bx_(bx.data()), by_(by.data()), ispc_(1.0 / spacing), kappa_(kappa),
          fill_(fill.is_none() ? nb::object() : std::move(fill)) {
        const size_t n = static_cast<size_t>((nx + 1) * (ny + 1));
        if (a.shape(0) != n || bx.shape(0) != n || by.shape(0) != n)
            throw std::invalid_argument("VMDObjective: tables must hold (nx + 1) * (ny + 1) cells");
        if (!(spacing > 0)) throw std::invalid_argument("VMDObjective: spacing must be > 0");
        description_ = "VMD (native)";
    }

    ~VMDObjective() override {
        if (fill_.is_valid() && Py_IsInitialized()) {
            nb::gil_scoped_acquire gil;
            fill_.reset();
        }
    }

    // --- OMPL overrides -----------------------------------------------------------------
    ob::Cost stateCost(const ob::State *) const override { return ob::Cost(0.0); }
    bool isSymmetric() const override { return false; }

    ob::Cost motionCost(const ob::State *s1, const ob::State *s2) const override {
        const double *p = xy(s1), *q = xy(s2);
        return ob::Cost(batch_cost(p[0], p[1], q[0], q[1]));
    }

    // kappa (|s1 s2| + max(0, |s2 g| - r)) with a goal (VMDObjective.motionCostHeuristic),
    // kappa |s1 s2| without one or when the cost-to-go carries the goal term.
    ob::Cost motionCostHeuristic(const ob::State *s1, const ob::State *s2) const override {
        const double *p = xy(s1), *q = xy(s2);
        const double x2 = q[0], y2 = q[1];
        double d = py_hypot(p[0] - x2, p[1] - y2);
        if (has_goal_ && !cost_to_go_) {
            const double e = py_hypot(x2 - gx_, y2 - gy_) - gr_;
            if (e > 0.0) d += e;
        }
        return ob::Cost(kappa_ * d);
    }

    ob::Cost motionCostBestEstimate(const ob::State *s1, const ob::State *s2) const override {
        const double *p = xy(s1), *q = xy(s2);
        return ob::Cost(kappa_ * py_hypot(p[0] - q[0], p[1] - q[1]));
    }

    // OMPL's default (its rejection sampler over motionCostHeuristic + costToGo), counted:
    // a direct ellipse sampler gains nothing here (docs/planning.md, "informed sampling").
    ob::InformedSamplerPtr allocInformedStateSampler(const ob::ProblemDefinitionPtr &pdef,
                                                     unsigned int max_calls) const override {
        ++informed_allocs_;
        return ob::OptimizationObjective::allocInformedStateSampler(pdef, max_calls);
    }

    // --- configuration ------------------------------------------------------------------
    // The goal disc (x, y, r) of the informed solution heuristic.
    void set_goal(double x, double y, double r) {
        has_goal_ = true;
        gx_ = x;
        gy_ = y;
        gr_ = r;
        if (cost_to_go_) install_cost_to_go();
    }
    void clear_goal() {
        has_goal_ = false;
        if (cost_to_go_) install_cost_to_go();
    }
    // With on: the goal term moves from motionCostHeuristic to OMPL's cost-to-go heuristic
    // (kappa max(0, |s g| - r)), which planners that call both (BIT*, informed samplers)
    // then see once each.
    void use_cost_to_go(bool on) {
        cost_to_go_ = on;
        install_cost_to_go();
    }
    bool has_goal() const { return has_goal_; }
    std::vector<double> goal() const { return {gx_, gy_, gr_}; }
    double kappa() const { return kappa_; }

    // (cost of (x1, y1) -> (x2, y2), cost of the reverse edge) as _edge_pair computes them.
    std::pair<double, double> edge_pair(double x1, double y1, double x2, double y2) const {
        return slow_pair(x1, y1, x2, y2, true);
    }
    // motionCost on coordinates (the batch answers included).
    double motion_cost(double x1, double y1, double x2, double y2) const {
        return batch_cost(x1, y1, x2, y2);
    }
    int64_t fills() const { return fills_; }
    int64_t informed_allocs() const { return informed_allocs_; }

private:
    void install_cost_to_go() {
        if (cost_to_go_ && has_goal_) {
            const double gx = gx_, gy = gy_, gr = gr_, k = kappa_;
            setCostToGoHeuristic([gx, gy, gr, k](const ob::State *s, const ob::Goal *) {
                const double *v = xy(s);
                const double e = py_hypot(v[0] - gx, v[1] - gy) - gr;
                return ob::Cost(e > 0.0 ? k * e : 0.0);
            });
        } else {
            setCostToGoHeuristic(ob::CostToGoHeuristic());
        }
    }

    bool inside(double x1, double y1, double x2, double y2) const {
        return x0_ <= x1 && x1 <= xm_ && x0_ <= x2 && x2 <= xm_ && y0_ <= y1 && y1 <= ym_ &&
               y0_ <= y2 && y2 <= ym_;
    }

    // Padded-table sums from (fx, fy) in steps (sx, sy): (sum A, sum Bx, sum By).
    void sums(int64_t n, double fx, double fy, double sx, double sy, double &a, double &bx,
              double &by) const {
        a = bx = by = 0.0;
        for (int64_t i = 0; i < n; ++i) {
            const int64_t k = static_cast<int64_t>(fy) * stride_ + static_cast<int64_t>(fx);
            a += a_[k];
            bx += bx_[k];
            by += by_[k];
            fx += sx;
            fy += sy;
        }
    }

    // The same sums with cell indices clamped to the grid (an edge leaving it).
    void clamped_sums(int64_t n, double fx, double fy, double sx, double sy, double &a,
                      double &bx, double &by) const {
        a = bx = by = 0.0;
        const int64_t mx = nx_ - 1, my = ny_ - 1;
        for (int64_t i = 0; i < n; ++i) {
            const int64_t ix = std::min<int64_t>(std::max<int64_t>(trunc_index(fx), 0), mx);
            const int64_t iy = std::min<int64_t>(std::max<int64_t>(trunc_index(fy), 0), my);
            const int64_t k = iy * stride_ + ix;
            a += a_[k];
            bx += bx_[k];
            by += by_[k];
            fx += sx;
            fy += sy;
        }
    }

    static int64_t trunc_index(double f) {
        // int(f) of Python for the clamped path; far-off values saturate (then clamp)
        if (f >= 9.0e15) return std::numeric_limits<int64_t>::max() / 2;
        if (f <= -9.0e15) return std::numeric_limits<int64_t>::min() / 2;
        return static_cast<int64_t>(f);
    }

    // _edge_pair: fill the box first when the grid is lazy and the sum is unknown.
    std::pair<double, double> slow_pair(double x1, double y1, double x2, double y2,
                                        bool may_fill) const {
        const double dx = x2 - x1, dy = y2 - y1;
        const double length = std::sqrt(dx * dx + dy * dy);
        if (length == 0.0) return {0.0, 0.0};
        const int64_t n = static_cast<int64_t>(length * ispc_) + 1;
        const double dn = static_cast<double>(n);
        const double inv = inv_;
        const double sx = dx * inv / dn, sy = dy * inv / dn;
        const double fx = (x1 - x0_) * inv + 0.5 * sx, fy = (y1 - y0_) * inv + 0.5 * sy;
        double a, bx, by;
        const bool in = inside(x1, y1, x2, y2);
        for (int pass = 0; pass < 2; ++pass) {
            if (in) sums(n, fx, fy, sx, sy, a, bx, by);
            else clamped_sums(n, fx, fy, sx, sy, a, bx, by);
            if (!(a != a) || !may_fill || !fill_.is_valid() || pass == 1) break;
            fill(x1, y1, x2, y2);
        }
        const double la = length * a;
        const double d = dx * bx + dy * by;
        return {(la - d) / dn, (la + d) / dn};
    }

    void fill(double x1, double y1, double x2, double y2) const {
        nb::gil_scoped_acquire gil;
        fill_(x1, y1, x2, y2);
        ++fills_;
    }

    // _batch_motion_cost_fn's motion_cost, line for line.
    double batch_cost(double x1, double y1, double x2, double y2) const {
        bool keep = false;
        if (x1 == cx_ && y1 == cy_) {  // rewiring: x -> n_i
            const size_t n = bx_s_.size();
            for (size_t i = ptr_; i < n; ++i) {
                if (bx_s_[i] == x2 && by_s_[i] == y2) {
                    ptr_ = i + 1;
                    return bc_s_[i];
                }
            }
            if (x2 == hx_ && y2 == hy_) return hb_;
        } else if (x2 == cx_ && y2 == cy_) {  // incoming: n_i -> x
            if (x1 == hx_ && y1 == hy_) return hf_;
            keep = true;
        } else {  // a new state: a new batch
            cx_ = x2;
            cy_ = y2;
            hx_ = x1;
            hy_ = y1;
            hf_ = hb_ = NAN;
            bx_s_.clear();
            by_s_.clear();
            bc_s_.clear();
            ptr_ = 0;
        }
        double fwd, bwd;
        if (inside(x1, y1, x2, y2)) {
            const double dx = x2 - x1, dy = y2 - y1;
            const double length = std::sqrt(dx * dx + dy * dy);
            if (length == 0.0) {
                fwd = bwd = 0.0;
            } else {
                const int64_t n = static_cast<int64_t>(length * ispc_) + 1;
                const double dn = static_cast<double>(n);
                const double r = inv_ / dn;
                const double sx = dx * r, sy = dy * r;
                double a, bx, by;
                sums(n, (x1 - x0_) * inv_ + 0.5 * sx, (y1 - y0_) * inv_ + 0.5 * sy, sx, sy, a, bx,
                     by);
                if (a != a) {  // a cell of a tile not built yet (lazy grid): fill, sum again
                    std::tie(fwd, bwd) = slow_pair(x1, y1, x2, y2, true);
                } else {
                    const double la = length * a;
                    const double d = dx * bx + dy * by;
                    fwd = (la - d) / dn;
                    bwd = (la + d) / dn;
                }
            }
        } else {
            std::tie(fwd, bwd) = slow_pair(x1, y1, x2, y2, true);
        }
        if (keep) {
            bx_s_.push_back(x1);
            by_s_.push_back(y1);
            bc_s_.push_back(bwd);
        } else if (hf_ != hf_ && x1 == hx_ && y1 == hy_ && x2 == cx_ && y2 == cy_) {
            hf_ = fwd;
            hb_ = bwd;
        }
        return fwd;
    }

    const double x0_, y0_, xm_, ym_, inv_;
    const int64_t nx_, ny_, stride_;
    Table ta_, tbx_, tby_;  // keep the numpy tables alive
    const double *a_, *bx_, *by_;
    const double ispc_, kappa_;
    nb::object fill_;
    bool has_goal_ = false, cost_to_go_ = false;
    double gx_ = 0.0, gy_ = 0.0, gr_ = 0.0;
    // the current batch (see _batch_motion_cost_fn)
    mutable double cx_ = NAN, cy_ = NAN, hx_ = NAN, hy_ = NAN, hf_ = NAN, hb_ = NAN;
    mutable std::vector<double> bx_s_, by_s_, bc_s_;
    mutable size_t ptr_ = 0;
    mutable int64_t fills_ = 0, informed_allocs_ = 0;
};

}  // namespace osn
