// PoseTask: e = [p_target − p; log(R_target Rᵀ)], J = [J_p; J_r⁻¹(e_R) J_ω].
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

// J_r⁻¹(φ) = I + ½[φ]× + (1/θ² − cot(θ/2)/(2θ)) [φ]×², θ = ‖φ‖, series 1/12 + θ²/720 near 0.
void right_jacobian_inverse(const double* phi, double* out) {
  const double x = phi[0], y = phi[1], z = phi[2];
  const double squared = x * x + y * y + z * z;
  const double theta = std::sqrt(squared);
  const double coefficient = theta < 1e-4
                                 ? 1.0 / 12.0 + squared / 720.0
                                 : 1.0 / squared - 1.0 / (2.0 * theta * std::tan(0.5 * theta));
  // [φ]×² = φφᵀ − ‖φ‖² I
  const double diagonal = 1.0 - coefficient * squared;
  const double xy = coefficient * x * y, xz = coefficient * x * z, yz = coefficient * y * z;
  const double matrix[9] = {diagonal + coefficient * x * x, xy - 0.5 * z, xz + 0.5 * y,
                            xy + 0.5 * z, diagonal + coefficient * y * y, yz - 0.5 * x,
                            xz - 0.5 * y, yz + 0.5 * x, diagonal + coefficient * z * z};
  for (int i = 0; i < 9; ++i) out[i] = matrix[i];
}

class PoseTask final : public TaskKernel {
 public:
  PoseTask(int kind, int id, std::vector<double> cost, double gain, bool has_orientation)
      : TaskKernel(std::move(cost), gain, false),
        kind_(kind),
        id_(id),
        has_orientation_(has_orientation) {}

  void set_target(const double* position, const double* quaternion) {
    mju_copy3(position_, position);
    mju_copy4(quaternion_, quaternion);
  }

  void error(const State& state, double* error) override {
    const double* position;
    const double* rotation;
    frame(state, &position, &rotation);
    mju_sub3(error, position_, position);
    double quaternion[4];
    mju_mat2Quat(quaternion, rotation);
    mju_negQuat(quaternion, quaternion);
    mju_mulQuat(quaternion, quaternion_, quaternion);
    mju_quat2Vel(error + 3, quaternion, 1.0);
  }

  void jacobian(const State& state, const double* error, double* jacobian) override {
    const int nv = state.model->nv;
    if (!has_orientation_) {
      frame_jacobian(state, jacobian, jacobian + 3 * nv);
      return;
    }
    angular_.resize(3 * nv);  // sized on the first step only
    frame_jacobian(state, jacobian, angular_.data());
    double inverse[9];
    right_jacobian_inverse(error + 3, inverse);
    mju_mulMatMat(jacobian + 3 * nv, inverse, angular_.data(), 3, 3, nv);
  }

 private:
  void frame(const State& state, const double** position, const double** rotation) const {
    const mjData* d = state.data;
    if (kind_ == mjOBJ_BODY) {
      *position = d->xpos + 3 * id_, *rotation = d->xmat + 9 * id_;
    } else if (kind_ == mjOBJ_SITE) {
      *position = d->site_xpos + 3 * id_, *rotation = d->site_xmat + 9 * id_;
    } else {
      *position = d->geom_xpos + 3 * id_, *rotation = d->geom_xmat + 9 * id_;
    }
  }

  void frame_jacobian(const State& state, double* linear, double* angular) const {
    if (kind_ == mjOBJ_BODY) {
      mj_jacBody(state.model, state.data, linear, angular, id_);
    } else if (kind_ == mjOBJ_SITE) {
      mj_jacSite(state.model, state.data, linear, angular, id_);
    } else {
      mj_jacGeom(state.model, state.data, linear, angular, id_);
    }
  }

  int kind_, id_;
  bool has_orientation_;
  double position_[3] = {0, 0, 0};
  double quaternion_[4] = {1, 0, 0, 0};
  std::vector<double> angular_;
};

}  // namespace

std::unique_ptr<TaskKernel> pose_task(int kind, int id, std::vector<double> cost, double gain,
                                      bool has_orientation) {
  return std::make_unique<PoseTask>(kind, id, std::move(cost), gain, has_orientation);
}

void set_pose_target(TaskKernel& task, const double* position, const double* quaternion) {
  static_cast<PoseTask&>(task).set_target(position, quaternion);
}

}  // namespace qpik
