// EqualityConstraintLimit: rows J dq = −g r of the model's connect, weld and joint equalities,
// r as mj_instantiateEquality's, world frame:
//   connect: r = p₁ − p₂, p_i = x_i + R_i a_i (or the sites), J = J_p(b₁, p₁) − J_p(b₂, p₂);
//   weld: p₁ = x₁ + R₁ c, p₂ = x₂ + R₂ a, then φ = log(R₂ᵀ R₁ R_rel),
//         J_φ = J_l⁻¹(φ) R₂ᵀ (J_ω(b₁) − J_ω(b₂));
//   joint: r = (q₁ − q₁₀) − Σ_k c_k (q₂ − q₂₀)^k, J = e₁ᵀ − (Σ_k k c_k (q₂ − q₂₀)^(k−1)) e₂ᵀ;
//   tendon: the same on fixed tendons' lengths L = Σ_w c_w q_w from tendon_length0.
#include "core.h"

namespace qpik {
namespace {

// One equality: its index, mjtEq type, whether it joins sites, and whether a weld constrains
// rotation (torquescale != 0).
struct Equation {
  int id, kind;
  bool sites, rotation;
};

class EqualityConstraintLimit final : public LimitKernel {
 public:
  EqualityConstraintLimit(int nv, std::vector<Equation> equations, double gain)
      : equations_(std::move(equations)), gain_(gain), jacobians_(4 * 3 * nv) {
    for (const Equation& e : equations_) rows_ += size(e);
  }

  int equalities() const override { return rows_; }

  void equality(const State& state, double* matrix, double* vector) override {
    const int nv = state.model->nv;
    mju_zero(matrix, rows_ * nv);
    for (const Equation& e : equations_) {
      if (e.kind == mjEQ_JOINT || e.kind == mjEQ_TENDON) {
        coupling(state, e, matrix, vector);
      } else {
        frames(state, e, matrix, vector);
      }
      for (int k = 0; k < size(e); ++k) vector[k] = -gain_ * vector[k];
      matrix += size(e) * nv;
      vector += size(e);
    }
  }

 private:
  static int size(const Equation& e) {
    return e.kind == mjEQ_JOINT || e.kind == mjEQ_TENDON ? 1 : e.kind == mjEQ_WELD && e.rotation ? 6 : 3;
  }

  // Joint position or fixed tendon length from its reference, its gradient added into row.
  static double length(const mjModel* m, const mjData* d, int kind, int id, double* row) {
    if (kind == mjEQ_JOINT) {
      row[m->jnt_dofadr[id]] += 1.0;
      return d->qpos[m->jnt_qposadr[id]] - m->qpos0[m->jnt_qposadr[id]];
    }
    double value = 0;
    for (int w = m->tendon_adr[id]; w < m->tendon_adr[id] + m->tendon_num[id]; ++w) {
      const int joint = m->wrap_objid[w];
      value += m->wrap_prm[w] * d->qpos[m->jnt_qposadr[joint]];
      row[m->jnt_dofadr[joint]] += m->wrap_prm[w];
    }
    return value - m->tendon_length0[id];
  }

  void coupling(const State& state, const Equation& e, double* row, double* residual) {
    const mjModel* m = state.model;
    const double* c = m->eq_data + mjNEQDATA * e.id;
    const int first = m->eq_obj1id[e.id], second = m->eq_obj2id[e.id];
    double r = length(m, state.data, e.kind, first, row) - c[0];
    if (second >= 0) {
      double* gradient = jacobians_.data();
      mju_zero(gradient, m->nv);
      const double x = length(m, state.data, e.kind, second, gradient);
      r -= x * (c[1] + x * (c[2] + x * (c[3] + x * c[4])));
      const double slope = c[1] + x * (2 * c[2] + x * (3 * c[3] + x * 4 * c[4]));
      for (int i = 0; i < m->nv; ++i) row[i] -= slope * gradient[i];
    }
    *residual = r;
  }

  void frames(const State& state, const Equation& e, double* block, double* residual) {
    const mjModel* m = state.model;
    const mjData* d = state.data;
    const int nv = m->nv;
    const double* eq = m->eq_data + mjNEQDATA * e.id;
    const int ids[2] = {m->eq_obj1id[e.id], m->eq_obj2id[e.id]};
    int bodies[2];
    double points[2][3];
    const double* rotations[2];
    double relative[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (int j = 0; j < 2; ++j) {
      if (e.sites) {
        bodies[j] = m->site_bodyid[ids[j]];
        mju_copy3(points[j], d->site_xpos + 3 * ids[j]);
        rotations[j] = d->site_xmat + 9 * ids[j];
      } else {
        bodies[j] = ids[j];
        rotations[j] = d->xmat + 9 * ids[j];
        // connect: anchors eq[0:3], eq[3:6]; weld: eq[3:6] (relative position), eq[0:3]
        const double* anchor = eq + 3 * ((e.kind == mjEQ_CONNECT) == (j == 1));
        mju_mulMatVec3(points[j], rotations[j], anchor);
        mju_addTo3(points[j], d->xpos + 3 * ids[j]);
      }
    }
    if (!e.sites && e.kind == mjEQ_WELD) {
      double unit[4];
      mju_copy4(unit, eq + 6);
      mju_normalize4(unit);
      mju_quat2Mat(relative, unit);
    }
    mju_sub3(residual, points[0], points[1]);
    if (e.rotation) {  // φ = log(R₂ᵀ R₁ R_rel)
      double product[9], rotation[9], quaternion[4];
      mju_mulMatTMat(product, rotations[1], rotations[0], 3, 3, 3);
      mju_mulMatMat(rotation, product, relative, 3, 3, 3);
      mju_mat2Quat(quaternion, rotation);
      mju_quat2Vel(residual + 3, quaternion, 1.0);
    }
    double* position[2] = {jacobians_.data(), jacobians_.data() + 3 * nv};
    double* angular[2] = {jacobians_.data() + 6 * nv, jacobians_.data() + 9 * nv};
    for (int j = 0; j < 2; ++j) {
      mj_jac(m, d, position[j], angular[j], points[j], bodies[j]);
    }
    for (int i = 0; i < 3 * nv; ++i) block[i] = position[0][i] - position[1][i];
    if (!e.rotation) return;
    for (int i = 0; i < 3 * nv; ++i) angular[0][i] -= angular[1][i];
    mju_mulMatTMat(angular[1], rotations[1], angular[0], 3, 3, nv);
    double inverse[9], left_inverse[9];
    right_jacobian_inverse(residual + 3, inverse);
    mju_transpose(left_inverse, inverse, 3, 3);
    mju_mulMatMat(block + 3 * nv, left_inverse, angular[1], 3, 3, nv);
  }

  std::vector<Equation> equations_;
  double gain_;
  int rows_ = 0;
  std::vector<double> jacobians_;  // J_p and J_ω of both frames, 3 x nv each
};

// equations: (id, mjtEq type, sites, rotation) of each equality, flattened.
std::unique_ptr<LimitKernel> make(const Parameters& p, const mjModel* m) {
  const std::vector<int> flat = p.ints("equations");
  if (flat.size() % 4 != 0) p.fail("equations must hold 4 ints per equality");
  std::vector<Equation> equations;
  for (std::size_t i = 0; i < flat.size(); i += 4) {
    const int* e = flat.data() + i;
    equations.push_back({e[0], e[1], e[2] != 0, e[3] != 0});
  }
  return std::make_unique<EqualityConstraintLimit>(m->nv, std::move(equations), p.number("gain"));
}

QPIK_LIMIT_KERNEL("equality_constraint", make);

}  // namespace
}  // namespace qpik
