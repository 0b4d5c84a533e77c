// FloorLimit: for each point x_k = x + R o_k of a geom (radius r), clearance
// d_k = x_k,z − r − h; each point with d_k < d_detect gives, with J_z the z row of the Jacobian
// of x_k fixed to the geom's body,
//   −J_z dq ≤ max(g (d_k − d_min), −s).
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

// One geom: its index and body, its points (3 each, in its frame) and their radius.
struct FloorGeom {
  int geom, body;
  std::vector<double> points;
  double radius;
  int count() const { return static_cast<int>(points.size() / 3); }
};

class FloorLimit final : public LimitKernel {
 public:
  FloorLimit(int nv, std::vector<FloorGeom> geoms, double height, double margin,
             double detection_distance, double gain, double max_step)
      : geoms_(std::move(geoms)),
        height_(height),
        margin_(margin),
        detection_distance_(detection_distance),
        gain_(gain),
        max_step_(max_step),
        jacobian_(3 * nv) {
    for (const FloorGeom& g : geoms_) rows_ += g.count();
  }

  int inequalities() const override { return rows_; }

  int inequality(const State& state, double* matrix, double* vector, int* labels) override {
    const mjModel* m = state.model;
    const mjData* d = state.data;
    const int nv = m->nv;
    int rows = 0, label = 0;
    for (const FloorGeom& g : geoms_) {
      for (int k = 0; k < g.count(); ++k, ++label) {
        double centre[3];
        mju_mulMatVec3(centre, d->geom_xmat + 9 * g.geom, g.points.data() + 3 * k);
        mju_addTo3(centre, d->geom_xpos + 3 * g.geom);
        const double clearance = centre[2] - g.radius - height_;
        if (clearance >= detection_distance_) continue;
        mj_jac(m, d, jacobian_.data(), nullptr, centre, g.body);
        double* row = matrix + rows * nv;
        for (int j = 0; j < nv; ++j) row[j] = -jacobian_[2 * nv + j];
        vector[rows] = std::fmax(gain_ * (clearance - margin_), -max_step_);
        labels[rows] = label;
        ++rows;
      }
    }
    return rows;
  }

 private:
  std::vector<FloorGeom> geoms_;
  double height_, margin_, detection_distance_, gain_, max_step_;
  std::vector<double> jacobian_;  // J_p of a point, 3 x nv
  int rows_ = 0;
};

// geoms: (geom, body) of each geom, flattened; counts (of points) and radii per geom; points:
// each geom's points (3 each), flattened.
std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel* m) {
  const std::vector<double> radii = p.doubles("radii");
  const int n = static_cast<int>(radii.size());
  const std::vector<int> geoms = p.ints("geoms", 2 * n), counts = p.ints("counts", n);
  int total = 0;
  for (int count : counts) total += count;
  const std::vector<double> points = p.doubles("points", 3 * total);
  std::vector<FloorGeom> floor;
  const double* point = points.data();
  for (int i = 0; i < n; ++i) {
    const int size = 3 * counts[i];
    floor.push_back({geoms[2 * i], geoms[2 * i + 1], std::vector<double>(point, point + size),
                     radii[i]});
    point += size;
  }
  return std::make_unique<FloorLimit>(m->nv, std::move(floor), p.number("height"),
                                      p.number("margin"), p.number("detection_distance"),
                                      p.number("gain"), p.number("max_step"));
}

QPIK_LIMIT_KERNEL("floor", make);

}  // namespace
}  // namespace qpik
