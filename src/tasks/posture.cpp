// PostureTask: e = q_target ⊖ q (mj_differentiatePos),
// J = blockdiag(I, …, J_l⁻¹(φ_j), …) with J_l⁻¹(φ) = J_r⁻¹(φ)ᵀ on each ball or free rotation.
#include "core.h"

namespace qpik {
namespace {

class PostureTask final : public TaskKernel {
 public:
  PostureTask(int nq, std::vector<double> cost, double gain, std::vector<int> rotations)
      : TaskKernel(std::move(cost), gain, true), target_(nq), rotations_(std::move(rotations)) {}

  void set_target(const double* values, int size) override {  // q_target (nq)
    expect_target(size, static_cast<int>(target_.size()));
    mju_copy(target_.data(), values, size);
  }

  void error(const State& state, double* error) override {
    mj_differentiatePos(state.model, error, 1.0, state.data->qpos, target_.data());
  }

  // TaskKernel::residual without J's zeros: A's row r is w_i times J's row i = kept_[r], the
  // unit row e_i or a row of a rotation's block (the same products).
  void residual(const State& state, double* error, double*, double* jacobian,
                double* target) override {
    const int nv = state.model->nv;
    this->error(state, error);
    mju_zero(jacobian, rows() * nv);
    for (int r = 0; r < rows(); ++r) {
      const int row = kept_[r];
      jacobian[r * nv + row] = cost_[row];
      target[r] = gain_ * cost_[row] * error[row];
    }
    for (int dof : rotations_) {
      double inverse[9];
      right_jacobian_inverse(error + dof, inverse);
      for (int r = 0; r < rows(); ++r) {
        const int row = kept_[r] - dof;
        if (row < 0 || row > 2) continue;
        for (int c = 0; c < 3; ++c) {
          jacobian[r * nv + dof + c] = inverse[c * 3 + row] * cost_[kept_[r]];
        }
      }
    }
  }

  // Row r's span: its DOF kept_[r], or the block of the rotation that holds it.
  void spans(int, int* spans) const override {
    for (int r = 0; r < rows(); ++r) {
      int first = kept_[r], last = kept_[r];
      for (int dof : rotations_) {
        if (dof <= kept_[r] && kept_[r] <= dof + 2) first = dof, last = dof + 2;
      }
      spans[2 * r] = first, spans[2 * r + 1] = last;
    }
  }

  void jacobian(const State& state, const double* error, double* jacobian) override {
    const int nv = state.model->nv;
    mju_zero(jacobian, nv * nv);
    for (int i = 0; i < nv; ++i) jacobian[i * nv + i] = 1.0;
    for (int dof : rotations_) {
      double inverse[9];
      right_jacobian_inverse(error + dof, inverse);
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) jacobian[(dof + r) * nv + dof + c] = inverse[c * 3 + r];
      }
    }
  }

 private:
  std::vector<double> target_;
  std::vector<int> rotations_;  // first DOF of each rotation weighed
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<PostureTask>(m->nq, p.doubles("cost", m->nv), p.number("gain"),
                                       p.ints("rotations"));
}

QPIK_TASK_KERNEL("posture", make);

}  // namespace
}  // namespace qpik
