// ComPolygonLimit: with c the world subtree CoM's xy, J_c its two Jacobian rows, per edge i
//   n_iᵀ J_c dq ≤ max(g (b_i − n_iᵀ c), −s)   (n_i outward unit, b_i the offset less the margin).
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class ComPolygonLimit final : public LimitKernel {
 public:
  ComPolygonLimit(int nv, std::vector<double> normals, std::vector<double> offsets, double gain,
                  double max_step)
      : normals_(std::move(normals)), offsets_(std::move(offsets)), jacobian_(3 * nv),
        gain_(gain), max_step_(max_step) {}

  int inequalities() const override { return static_cast<int>(offsets_.size()); }

  int inequality(const State& state, double* matrix, double* vector, int* labels) override {
    const int nv = state.model->nv;
    com_jacobian(state.model, state.data, jacobian_.data());
    const double* com = state.data->subtree_com;
    const int edges = inequalities();
    for (int i = 0; i < edges; ++i) {
      const double nx = normals_[2 * i], ny = normals_[2 * i + 1];
      for (int j = 0; j < nv; ++j) {
        matrix[i * nv + j] = nx * jacobian_[j] + ny * jacobian_[nv + j];
      }
      const double gap = offsets_[i] - (nx * com[0] + ny * com[1]);
      vector[i] = std::fmax(gain_ * gap, -max_step_);
      labels[i] = i;
    }
    return edges;
  }

 private:
  std::vector<double> normals_, offsets_, jacobian_;
  double gain_, max_step_;
};

std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel* m) {
  std::vector<double> offsets = p.doubles("offsets", -1);
  std::vector<double> normals = p.doubles("normals", 2 * static_cast<int>(offsets.size()));
  return std::make_unique<ComPolygonLimit>(m->nv, std::move(normals), std::move(offsets),
                                           p.number("gain"), p.number("max_step"));
}

QPIK_LIMIT_KERNEL("com_polygon", make);

}  // namespace
}  // namespace qpik
