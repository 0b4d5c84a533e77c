// LookAtTask: e = d − a with d = (p_target − p) / r, a = R a_local,
// J = (I − d dᵀ) J_p / r − [a]× J_ω; e = 0, J = 0 nearer than SHORTEST_SIGHT to the point.
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

class LookAtTask final : public TaskKernel {
 public:
  LookAtTask(int nv, int kind, int id, const std::vector<double>& axis, std::vector<double> cost,
             double gain, double shortest_sight)
      : TaskKernel(std::move(cost), gain, false), frame_{kind, id}, linear_(3 * nv),
        angular_(3 * nv), shortest_sight_(shortest_sight) {
    mju_copy3(axis_, axis.data());
  }

  // LookAtTask.point (3)
  void set_target(const double* values, int size) override {
    expect_target(size, 3);
    mju_copy3(point_, values);
  }

  // (0, θ): AxisTask.goal_error
  bool goal_error(const State& state, double* scratch, double* errors) override {
    errors[0] = 0.0;
    errors[1] = 0.0;
    if (rows() < size()) return true;
    error(state, scratch);
    double axis[3], sight[3], direction[3], cross[3];
    pointing(state, axis, sight);
    mju_add3(direction, scratch, axis);
    mju_cross(cross, axis, direction);
    errors[1] = std::atan2(std::sqrt(mju_dot3(cross, cross)), mju_dot3(axis, direction));
    return true;
  }

  void error(const State& state, double* error) override {
    double axis[3], sight[3];
    const double distance = pointing(state, axis, sight);
    if (distance < shortest_sight_) {
      mju_zero3(error);
      return;
    }
    for (int i = 0; i < 3; ++i) error[i] = sight[i] / distance - axis[i];
  }

  void jacobian(const State& state, const double*, double* jacobian) override {
    const int nv = state.model->nv;
    double axis[3], sight[3];
    const double distance = pointing(state, axis, sight);
    if (distance < shortest_sight_) {
      mju_zero(jacobian, 3 * nv);
      return;
    }
    double direction[3];
    for (int i = 0; i < 3; ++i) direction[i] = sight[i] / distance;
    frame_.jacobian(state, linear_.data(), angular_.data());
    for (int j = 0; j < nv; ++j) {
      const double v[3] = {linear_[j], linear_[nv + j], linear_[2 * nv + j]};
      const double w[3] = {angular_[j], angular_[nv + j], angular_[2 * nv + j]};
      const double along = mju_dot3(direction, v);
      double column[3];
      mju_cross(column, w, axis);
      for (int i = 0; i < 3; ++i) {
        jacobian[i * nv + j] = (v[i] - direction[i] * along) / distance + column[i];
      }
    }
  }

 private:
  // a (3) and p_target − p (3); returns r = ‖p_target − p‖.
  double pointing(const State& state, double* axis, double* sight) const {
    const double* position;
    const double* rotation;
    frame_.pose(state.data, &position, &rotation);
    mju_mulMatVec3(axis, rotation, axis_);
    mju_sub3(sight, point_, position);
    return std::sqrt(mju_dot3(sight, sight));
  }

  Frame frame_;
  std::vector<double> linear_, angular_;
  double shortest_sight_;
  double axis_[3];
  double point_[3] = {0, 0, 0};
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel* m) {
  return std::make_unique<LookAtTask>(m->nv, p.integer("kind"), p.integer("id"),
                                      p.doubles("axis", 3), p.doubles("cost", 3),
                                      p.number("gain"), p.number("shortest_sight"));
}

QPIK_TASK_KERNEL("look_at", make);

}  // namespace
}  // namespace qpik
