// PoseTask: e = [p_target − p; log(R_target Rᵀ)], J = [J_p; J_r⁻¹(e_R) J_ω].
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class PoseTask final : public TaskKernel {
 public:
  PoseTask(int kind, int id, std::vector<double> cost, double gain, bool has_orientation)
      : TaskKernel(std::move(cost), gain, false),
        frame_{kind, id},
        has_orientation_(has_orientation) {}

  void set_target(const double* position, const double* quaternion) {
    mju_copy3(position_, position);
    mju_copy4(quaternion_, quaternion);
  }

  void error(const State& state, double* error) override {
    const double* position;
    const double* rotation;
    frame_.pose(state.data, &position, &rotation);
    mju_sub3(error, position_, position);
    orientation_error(quaternion_, rotation, error + 3);
  }

  void jacobian(const State& state, const double* error, double* jacobian) override {
    const int nv = state.model->nv;
    if (!has_orientation_) {
      frame_.jacobian(state, jacobian, jacobian + 3 * nv);
      return;
    }
    angular_.resize(3 * nv);  // sized on the first step only
    frame_.jacobian(state, jacobian, angular_.data());
    double inverse[9];
    right_jacobian_inverse(error + 3, inverse);
    mju_mulMatMat(jacobian + 3 * nv, inverse, angular_.data(), 3, 3, nv);
  }

 private:
  Frame frame_;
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
