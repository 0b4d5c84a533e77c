// BaseHeadingTask: e = α + p₃/(p₂+p₃) β for ρ ≥ R, η within R: the polar bearing-and-heading law.
#include <cmath>

#include "core.h"

namespace qpik {
namespace {

// numpy's np.mod: the remainder with the divisor's sign.
double python_mod(double a, double b) {
  double mod = std::fmod(a, b);
  if (mod != 0.0) {
    if ((b < 0.0) != (mod < 0.0)) mod += b;
  } else {
    mod = std::copysign(0.0, b);
  }
  return mod;
}

// angle wrapped into (−π, π].
double wrap_angle(double angle) {
  const double wrapped = M_PI - python_mod(M_PI - angle, 2.0 * M_PI);
  return wrapped > -M_PI ? wrapped : M_PI;
}

struct Polar {
  double distance, bearing, approach, heading_error;
};

// ρ = ‖(x_g − x, y_g − y)‖, α = atan2(y_g − y, x_g − x) − θ + kπ ∈ (−π/2, π/2],
// η = θ_g − θ, β = η − α = θ_g − atan2(y_g − y, x_g − x) + |k|π (both wrapped into (−π, π]):
// β from the position alone, so that rounding in a turn cannot carry it across ±π.
Polar polar_coordinates(const double* pose, const double* goal) {
  // + 0.0 makes a -0.0 difference 0.0: at ρ = 0, atan2(0, 0) = 0, never ±π by the zeros' signs.
  const double dx = goal[0] - pose[0] + 0.0, dy = goal[1] - pose[1] + 0.0;
  const double toward = std::atan2(dy, dx);
  double bearing = wrap_angle(toward - pose[2]);
  double backing = 0.0;
  if (bearing > 0.5 * M_PI) {
    bearing = bearing - M_PI;
    backing = M_PI;
  } else if (bearing <= -0.5 * M_PI) {
    bearing = bearing + M_PI;
    backing = M_PI;
  }
  return {std::hypot(dx, dy), bearing, wrap_angle(goal[2] - toward + backing),
          wrap_angle(goal[2] - pose[2])};
}

class BaseHeadingTask final : public TaskKernel {
 public:
  BaseHeadingTask(const int* dofs, const int* qpos, double cost, double bearing_gain,
                  double heading_gain, double blend_radius, bool heading_only)
      : TaskKernel({cost}, bearing_gain + heading_gain, false),
        bearing_gain_(bearing_gain),
        heading_gain_(heading_gain),
        blend_radius_(blend_radius),
        heading_only_(heading_only) {
    for (int i = 0; i < 3; ++i) dofs_[i] = dofs[i], qpos_[i] = qpos[i];
  }

  void set_target(const double* values, int size) override {  // the goal [x, y, θ]
    expect_target(size, 3);
    mju_copy3(goal_, values);
  }

  // (0, |η|): the heading error counts as an orientation error; (0, 0) at cost 0.
  bool goal_error(const State& state, double*, double* errors) override {
    errors[0] = 0.0;
    errors[1] = rows() > 0 ? std::fabs(polar(state).heading_error) : 0.0;
    return true;
  }

  Polar polar(const State& state) const {
    const double* q = state.data->qpos;
    const double pose[3] = {q[qpos_[0]], q[qpos_[1]], q[qpos_[2]]};
    const double moved[3] = {pose[0], pose[1], goal_[2]};
    return polar_coordinates(pose, heading_only_ ? moved : goal_);
  }

  void error(const State& state, double* error) override {
    const Polar p = polar(state);
    error[0] = p.distance < blend_radius_ ? p.heading_error : far(p);
  }

  // J = the unit row of the yaw: turning is this task's, driving the base's pose task's.
  void jacobian(const State& state, const double*, double* jacobian) override {
    mju_zero(jacobian, state.model->nv);
    jacobian[dofs_[2]] = 1.0;
  }

 private:
  double far(const Polar& p) const { return p.bearing + heading_gain_ / gain_ * p.approach; }

  int dofs_[3], qpos_[3];
  double bearing_gain_, heading_gain_, blend_radius_;
  bool heading_only_;
  double goal_[3] = {0, 0, 0};
};

std::unique_ptr<TaskKernel> make(const Parameters& p, const mjModel*) {
  const std::vector<int> dofs = p.ints("dofs", 3), qpos = p.ints("qpos", 3);
  return std::make_unique<BaseHeadingTask>(dofs.data(), qpos.data(), p.number("cost"),
                                           p.number("bearing_gain"), p.number("heading_gain"),
                                           p.number("blend_radius"), p.flag("heading_only"));
}

QPIK_TASK_KERNEL("base_heading", make);

}  // namespace
}  // namespace qpik
