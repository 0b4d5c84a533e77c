// CollisionAvoidanceLimit: for each pair (a, b), each of its points of signed distance
// d < d_detect (mj_geomDistance's closest points p_a, p_b; or against a plane, each of the other
// geom's points: its height above the plane less its radius), with n the unit normal from a to b
// and Δ = J_b(p_b) − J_a(p_a):
//   −nᵀ Δ dq ≤ max(g (d − d_min), −s);
// then at the closest point, with Ω = ρ (J^ω_b − J^ω_a) (ρ the sum of the bounding radii):
//   ±Δ dq ≤ s,   ±Ω dq ≤ s   (12 rows).
#include <algorithm>
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

constexpr int kStepRows = 12;  // ± the six relative motions

// One pair: its geoms, their bodies, whether both have bounding spheres, and the sum of their
// radii; against a plane (plane 0 for geom a, 1 for geom b, else −1), the other geom's points
// (3 each, in its frame) and their radius.
struct GeomPair {
  int geom_a, geom_b, body_a, body_b;
  bool bounded;
  double radii;
  int plane;
  std::vector<double> points;  // one point, unused, where plane < 0
  double point_radius;
  int count() const { return static_cast<int>(points.size() / 3); }
};

// A point of a pair: its signed distance, nearest points on a then b, unit normal from a to b.
struct Contact {
  double distance;
  double fromto[6];
  double normal[3];
};

class CollisionAvoidanceLimit final : public LimitKernel {
 public:
  CollisionAvoidanceLimit(int nv, std::vector<GeomPair> pairs, double minimum_distance,
                          double detection_distance, double gain, double max_step)
      : pairs_(std::move(pairs)),
        minimum_distance_(minimum_distance),
        detection_distance_(detection_distance),
        gain_(gain),
        max_step_(max_step),
        jacobians_(4 * 3 * nv) {
    std::size_t most = 1;
    for (const GeomPair& p : pairs_) {
      first_labels_.push_back(rows_);
      rows_ += p.count() + kStepRows;
      most = std::max(most, static_cast<std::size_t>(p.count()));
    }
    contacts_.resize(most);
  }

  int inequalities() const override { return rows_; }

  int inequality(const State& state, double* matrix, double* vector, int* labels) override {
    const mjModel* m = state.model;
    mjData* d = state.data;
    const int nv = m->nv;
    int rows = 0;
    for (int pair = 0; pair < static_cast<int>(pairs_.size()); ++pair) {
      const GeomPair& p = pairs_[pair];
      double centres[3];
      mju_sub3(centres, d->geom_xpos + 3 * p.geom_a, d->geom_xpos + 3 * p.geom_b);
      if (p.bounded && mju_norm3(centres) - p.radii >= detection_distance_) continue;
      const int count = contacts(m, d, p);
      int near = 0, closest = -1;
      for (int k = 0; k < count; ++k) {
        if (contacts_[k].distance >= detection_distance_) continue;
        ++near;
        if (closest < 0 || contacts_[k].distance < contacts_[closest].distance) closest = k;
      }
      if (near == 0) continue;
      double* linear_a = jacobians_.data();
      double* linear_b = linear_a + 3 * nv;
      double* angular_a = linear_b + 3 * nv;
      double* angular_b = angular_a + 3 * nv;
      double* relative = matrix + (rows + near) * nv;  // the step rows: Δ, Ω, then −Δ, −Ω
      const int first = first_labels_[pair];
      int row = rows;
      for (int k = 0; k < count; ++k) {
        const Contact& c = contacts_[k];
        if (c.distance >= detection_distance_) continue;
        mj_jac(m, d, linear_a, angular_a, c.fromto, p.body_a);
        mj_jac(m, d, linear_b, angular_b, c.fromto + 3, p.body_b);
        double* distance_row = matrix + row * nv;
        for (int j = 0; j < nv; ++j) {
          distance_row[j] = -(c.normal[0] * (linear_b[j] - linear_a[j]) +
                              c.normal[1] * (linear_b[nv + j] - linear_a[nv + j]) +
                              c.normal[2] * (linear_b[2 * nv + j] - linear_a[2 * nv + j]));
        }
        vector[row] = std::fmax(gain_ * (c.distance - minimum_distance_), -max_step_);
        labels[row] = first + k;
        ++row;
        if (k != closest) continue;
        for (int i = 0; i < 3 * nv; ++i) {
          relative[i] = linear_b[i] - linear_a[i];
          relative[3 * nv + i] = (angular_b[i] - angular_a[i]) * p.radii;
        }
      }
      for (int i = 0; i < 6 * nv; ++i) relative[6 * nv + i] = -relative[i];
      for (int r = 0; r < kStepRows; ++r) {
        vector[row + r] = max_step_;
        labels[row + r] = first + p.count() + r;
      }
      rows = row + kStepRows;
    }
    return rows;
  }

 private:
  // The pair's points into contacts_, in their order; returns how many.
  int contacts(const mjModel* m, mjData* d, const GeomPair& p) {
    if (p.plane < 0) {
      Contact& c = contacts_[0];
      c.distance = mj_geomDistance(m, d, p.geom_a, p.geom_b, detection_distance_, c.fromto);
      unit_normal(d, p, c.distance, c.fromto, c.normal);
      return 1;
    }
    // x_k = x + R o_k, h_k = nᵀ(x_k − x_plane), d_k = h_k − r; nearest points x_k − r n on the
    // other geom and x_k − h_k n on the plane; the normal n (the plane's z) from a to b.
    const int plane = p.plane == 0 ? p.geom_a : p.geom_b;
    const int other = p.plane == 0 ? p.geom_b : p.geom_a;
    const double* frame = d->geom_xmat + 9 * plane;
    const double up[3] = {frame[2], frame[5], frame[8]};
    const double sign = p.plane == 0 ? 1.0 : -1.0;
    for (int k = 0; k < p.count(); ++k) {
      Contact& c = contacts_[k];
      double centre[3], offset[3];
      mju_mulMatVec3(centre, d->geom_xmat + 9 * other, p.points.data() + 3 * k);
      mju_addTo3(centre, d->geom_xpos + 3 * other);
      mju_sub3(offset, centre, d->geom_xpos + 3 * plane);
      const double height = mju_dot3(offset, up);
      double* on_plane = c.fromto + (p.plane == 0 ? 0 : 3);
      double* on_other = c.fromto + (p.plane == 0 ? 3 : 0);
      for (int i = 0; i < 3; ++i) {
        on_other[i] = centre[i] - p.point_radius * up[i];
        on_plane[i] = centre[i] - height * up[i];
        c.normal[i] = sign * up[i];
      }
      c.distance = height - p.point_radius;
    }
    return p.count();
  }

  // n from a to b at the closest points, or between the centres where the points coincide.
  static void unit_normal(const mjData* d, const GeomPair& p, double distance,
                          const double* fromto, double* normal) {
    mju_sub3(normal, fromto + 3, fromto);
    double length = mju_norm3(normal);
    if (length > 1e-12) {
      for (int k = 0; k < 3; ++k) normal[k] = (distance >= 0.0 ? 1.0 : -1.0) * normal[k] / length;
      return;
    }
    mju_sub3(normal, d->geom_xpos + 3 * p.geom_b, d->geom_xpos + 3 * p.geom_a);
    length = mju_norm3(normal);
    if (length > 1e-12) {
      for (int k = 0; k < 3; ++k) normal[k] /= length;
    } else {
      normal[0] = 0.0, normal[1] = 0.0, normal[2] = 1.0;
    }
  }

  std::vector<GeomPair> pairs_;
  double minimum_distance_, detection_distance_, gain_, max_step_;
  std::vector<double> jacobians_;  // J_p and J_ω at both points of a contact, 3 x nv each
  std::vector<Contact> contacts_;  // a pair's points, sized for the most
  std::vector<int> first_labels_;  // each pair's first label: its points', then its step rows'
  int rows_ = 0;
};

// geoms: (geom a, geom b, body a, body b) of each pair, flattened; bounded, radii, planes,
// counts (of points) and point_radii per pair; points: each pair's points (3 each), flattened.
std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel* m) {
  const std::vector<double> radii = p.doubles("radii");
  const int n = static_cast<int>(radii.size());
  const std::vector<int> geoms = p.ints("geoms", 4 * n), bounded = p.ints("bounded", n),
                         planes = p.ints("planes", n), counts = p.ints("counts", n);
  const std::vector<double> point_radii = p.doubles("point_radii", n);
  int total = 0;
  for (int count : counts) total += count;
  const std::vector<double> points = p.doubles("points", 3 * total);
  std::vector<GeomPair> pairs;
  const double* point = points.data();
  for (int i = 0; i < n; ++i) {
    const int* g = geoms.data() + 4 * i;
    const int size = 3 * counts[i];
    pairs.push_back({g[0], g[1], g[2], g[3], bounded[i] != 0, radii[i], planes[i],
                     std::vector<double>(point, point + size), point_radii[i]});
    point += size;
  }
  return std::make_unique<CollisionAvoidanceLimit>(
      m->nv, std::move(pairs), p.number("minimum_distance"), p.number("detection_distance"),
      p.number("gain"), p.number("max_step"));
}

QPIK_LIMIT_KERNEL("collision_avoidance", make);

}  // namespace
}  // namespace qpik
