// qpik._core: the compiled step and solve loop, driven by qpik/compiled.py.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include "core.h"

namespace nb = nanobind;

namespace {

using Doubles = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Ints = nb::ndarray<const int, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Array = nb::ndarray<nb::numpy, double>;

std::vector<double> doubles(const Doubles& array) {
  return {array.data(), array.data() + array.shape(0)};
}

std::vector<int> ints(const Ints& array) { return {array.data(), array.data() + array.shape(0)}; }

// A fresh numpy array of shape (rows, columns), or (rows,) when columns < 0, owning its copy.
Array fresh(const double* values, std::size_t rows, long columns = -1) {
  const std::size_t count = rows * (columns < 0 ? 1 : static_cast<std::size_t>(columns));
  double* data = new double[count ? count : 1];
  std::copy(values, values + count, data);
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  if (columns < 0) return Array(data, {rows}, owner);
  return Array(data, {rows, static_cast<std::size_t>(columns)}, owner);
}

// The plan of one (configuration, tasks, limits): its kernels and buffers.
class PyPlan {
 public:
  PyPlan(std::uintptr_t model, std::uintptr_t data)
      : plan_(reinterpret_cast<const mjModel*>(model), reinterpret_cast<mjData*>(data)) {}

  void add_pose(int kind, int id, const Doubles& cost, double gain, bool has_orientation) {
    plan_.add_task(qpik::pose_task(kind, id, doubles(cost), gain, has_orientation));
  }
  void add_posture(const Doubles& cost, double gain, const Ints& rotations) {
    const mjModel* m = plan_.model();
    plan_.add_task(qpik::posture_task(m->nq, doubles(cost), gain, ints(rotations)));
  }
  void add_com(const Doubles& cost, double gain) {
    plan_.add_task(qpik::com_task(doubles(cost), gain));
  }
  void add_damping(const Doubles& cost) { plan_.add_task(qpik::damping_task(doubles(cost))); }
  void add_relative_pose(int kind, int id, int root_kind, int root_id, const Doubles& cost,
                         double gain, bool has_orientation) {
    plan_.add_task(qpik::relative_pose_task(plan_.model()->nv, {kind, id}, {root_kind, root_id},
                                            doubles(cost), gain, has_orientation));
  }
  void add_base_heading(const Ints& dofs, const Ints& qpos, double cost, double bearing_gain,
                        double heading_gain, double blend_radius) {
    plan_.add_task(qpik::base_heading_task(dofs.data(), qpos.data(), cost, bearing_gain,
                                           heading_gain, blend_radius));
  }
  void add_joint_position(const Ints& qpos, const Ints& dofs, const Doubles& low,
                          const Doubles& high, double gain, const Ints& ball_qpos,
                          const Ints& ball_dofs, const Doubles& ball_max,
                          const Doubles& ball_tilt, const Doubles& ball_band, double margin,
                          double slide, double axis_angle) {
    qpik::Balls balls{ints(ball_qpos),  ints(ball_dofs), doubles(ball_max), doubles(ball_tilt),
                      doubles(ball_band), margin,          slide,             axis_angle};
    plan_.add_limit(qpik::joint_position_limit(ints(qpos), ints(dofs), doubles(low),
                                               doubles(high), gain, std::move(balls)));
  }
  void add_joint_velocity(const Ints& dofs, const Doubles& max_velocity) {
    plan_.add_limit(qpik::joint_velocity_limit(ints(dofs), doubles(max_velocity)));
  }
  // equations: (id, mjtEq type, sites, rotation) of each equality, flattened.
  void add_equality_constraint(const Ints& equations, double gain) {
    std::vector<qpik::Equation> list;
    for (std::size_t i = 0; i + 4 <= equations.shape(0); i += 4) {
      const int* e = equations.data() + i;
      list.push_back({e[0], e[1], e[2] != 0, e[3] != 0});
    }
    plan_.add_limit(qpik::equality_constraint_limit(plan_.model()->nv, std::move(list), gain));
  }
  // geoms: (geom a, geom b, body a, body b) of each pair, flattened; bounded, radii, planes,
  // counts (of points) and point_radii per pair; points: each pair's points (3 each), flattened.
  void add_collision_avoidance(const Ints& geoms, const Ints& bounded, const Doubles& radii,
                               const Ints& planes, const Ints& counts, const Doubles& points,
                               const Doubles& point_radii, double minimum_distance,
                               double detection_distance, double gain, double max_step) {
    std::vector<qpik::GeomPair> pairs;
    const double* point = points.data();
    for (std::size_t i = 0; i < radii.shape(0); ++i) {
      const int* g = geoms.data() + 4 * i;
      const int size = 3 * counts.data()[i];
      pairs.push_back({g[0], g[1], g[2], g[3], bounded.data()[i] != 0, radii.data()[i],
                       planes.data()[i], std::vector<double>(point, point + size),
                       point_radii.data()[i]});
      point += size;
    }
    plan_.add_limit(qpik::collision_avoidance_limit(plan_.model()->nv, std::move(pairs),
                                                    minimum_distance, detection_distance, gain,
                                                    max_step));
  }
  void add_diff_drive(const Ints& dofs, int yaw_qpos, double wheel_radius, double track_width,
                      double max_wheel_speed) {
    plan_.add_limit(qpik::diff_drive_limit(plan_.model()->nv, dofs.data(), yaw_qpos,
                                           wheel_radius, track_width, max_wheel_speed));
  }

  long daqp_heap_allocations() const { return plan_.daqp_heap_allocations(); }

  // Each task's priority level (0, 1, ..., each used); before finish().
  void set_levels(const Ints& levels) { plan_.set_levels(ints(levels)); }
  // Each task's rows in the QP (its rows of nonzero cost), in the order added.
  std::vector<int> task_rows() {
    std::vector<int> rows;
    for (int t = 0; t < plan_.task_count(); ++t) rows.push_back(plan_.task(t).rows());
    return rows;
  }

  qpik::Layout finish() {
    plan_.finish();
    return plan_.layout();
  }

  // target: the 4x4 transform (its translation is read), quaternion: its rotation [w, x, y, z].
  void set_pose_target(int index, const Matrix& target, const Doubles& quaternion) {
    const double* t = target.data();
    const double position[3] = {t[3], t[7], t[11]};
    qpik::set_pose_target(plan_.task(index), position, quaternion.data());
  }
  void set_relative_pose_target(int index, const Matrix& target, const Doubles& quaternion) {
    const double* t = target.data();
    const double position[3] = {t[3], t[7], t[11]};
    qpik::set_relative_pose_target(plan_.task(index), position, quaternion.data());
  }
  void set_com_target(int index, const Doubles& xyz) {
    qpik::set_com_target(plan_.task(index), xyz.data());
  }
  void set_posture_target(int index, const Doubles& q) {
    qpik::set_posture_target(plan_.task(index), q.data());
  }
  void set_heading_goal(int index, const Doubles& goal, bool heading_only) {
    qpik::set_heading_goal(plan_.task(index), goal.data(), heading_only);
  }

  // One step; the record (see Layout) is a fresh array.
  Array step(double dt, double damping, std::optional<Doubles> adaptive) {
    const int size = plan_.layout().size;
    double* record = new double[size];
    nb::capsule owner(record, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    plan_.step(dt, damping, adaptive ? adaptive->data() : nullptr, record);
    return Array(record, {static_cast<std::size_t>(size)}, owner);
  }

  nb::dict solve(const Ints& frame_tasks, const Ints& heading_tasks, double position_tol,
                 double orientation_tol, const Ints& restart_qpos,
                 const Doubles& restart_low, const Doubles& restart_high, int restarts,
                 double dt, double damping, std::optional<Doubles> adaptive, int max_iters,
                 double deadline, nb::callable draw, nb::callable retry) {
    qpik::Goals goals;
    goals.frames = ints(frame_tasks);
    goals.headings = ints(heading_tasks);
    goals.position_tol = position_tol, goals.orientation_tol = orientation_tol;
    qpik::Restarts starts{ints(restart_qpos), doubles(restart_low), doubles(restart_high),
                          restarts};
    auto uniforms = [&draw](std::size_t count) {
      Doubles drawn = nb::cast<Doubles>(draw(count));
      return std::vector<double>(drawn.data(), drawn.data() + drawn.shape(0));
    };
    const std::size_t size = plan_.layout().size;
    auto solved = [&retry, size](double* record) {  // retry gets the record itself, writable
      return nb::cast<bool>(retry(nb::ndarray<nb::numpy, double>(record, {size}, nb::handle())));
    };
    qpik::Solution s = qpik::solve(plan_, goals, starts, dt, damping,
                                   adaptive ? adaptive->data() : nullptr, max_iters, deadline,
                                   uniforms, solved);
    const mjModel* m = plan_.model();
    const qpik::Attempt& best = s.best;
    const std::size_t steps = best.steps();
    nb::dict result;
    result["score"] = best.score;
    result["attempts"] = s.attempts;
    result["failed_attempts"] = s.failed_attempts;
    result["total_iterations"] = s.total_iterations;
    result["error_history"] = fresh(best.history.data(), steps + 1, 2);
    result["trajectory"] = fresh(best.trajectory.data(), steps + 1, m->nq);
    result["displacements"] = fresh(best.displacements.data(), steps, m->nv);
    result["step_times"] = fresh(best.times.data(), steps);
    result["records"] = fresh(best.records.data(), steps, size);
    return result;
  }

 private:
  qpik::Plan plan_;
};

}  // namespace

NB_MODULE(_core, module) {
  module.doc() = "qpik's compiled core: the step's kernels, its QP (DAQP) and the solve loop.";
  module.attr("MUJOCO_HEADER_VERSION") = mjVERSION_HEADER;
  module.def("mujoco_library_version", [] { return mj_version(); },
             "mj_version() of the libmujoco this extension loaded.");
  module.attr("NON_FINITE") = qpik::kNonFinite;
  module.attr("LARGEST") = qpik::kLargest;
  module.attr("ORTHONORMAL_TOLERANCE") = qpik::kOrthonormalTolerance;
  module.attr("PRIMAL_TOLERANCE") = qpik::kPrimalTolerance;
  module.attr("LEVEL_TOLERANCE") = qpik::kLevelTolerance;
  module.attr("MARGIN") = qpik::kMargin;
  module.attr("RANK_TOLERANCE") = qpik::kRankTolerance;
  module.attr("FEASIBILITY_TOLERANCE") = qpik::kFeasibilityTolerance;
  module.attr("STALL_ITERS") = qpik::kStallIters;
  module.attr("STALL_FACTOR") = qpik::kStallFactor;
  module.def(
      "pose_target",
      [](const Matrix& value, nb::ndarray<double, nb::shape<4>, nb::c_contig> quaternion) {
        if (value.shape(0) != 4 || value.shape(1) != 4) return false;
        const double* t = value.data();
        for (int k = 0; k < 16; ++k) {
          if (!(std::fabs(t[k]) <= qpik::kLargest)) return false;  // also NaN
        }
        if (t[12] != 0.0 || t[13] != 0.0 || t[14] != 0.0 || t[15] != 1.0) return false;
        // se3.transform's test, in its order of operations: det > 0, columns orthonormal.
        const double a = t[0], b = t[1], c = t[2], d = t[4], e = t[5], f = t[6], g = t[8],
                     h = t[9], i = t[10];
        const double determinant = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
        const double gram[6] = {a * a + d * d + g * g - 1.0, b * b + e * e + h * h - 1.0,
                                c * c + f * f + i * i - 1.0, a * b + d * e + g * h,
                                a * c + d * f + g * i,       b * c + e * f + h * i};
        double largest = 0.0;
        for (double x : gram) largest = std::fmax(largest, std::fabs(x));
        if (determinant <= 0.0 || largest > qpik::kOrthonormalTolerance) return false;
        const double rotation[9] = {a, b, c, d, e, f, g, h, i};
        mju_mat2Quat(quaternion.data(), rotation);
        return true;
      },
      "Whether a 4x4 pose passes se3.transform's checks; if so, its rotation's quaternion "
      "[w, x, y, z] is written to quaternion.");
  module.def(
      "integrate",
      [](std::uintptr_t model, std::uintptr_t data, const Doubles& dq) {
        const mjModel* m = reinterpret_cast<const mjModel*>(model);
        if (static_cast<int>(dq.shape(0)) != m->nv) return false;
        for (std::size_t i = 0; i < dq.shape(0); ++i) {
          if (!(std::fabs(dq.data()[i]) <= qpik::kLargest)) return false;  // also NaN
        }
        qpik::integrate(m, reinterpret_cast<mjData*>(data), dq.data());
        return true;
      },
      "q ← q ⊕ dq and kinematics, as Configuration.integrate; False (nothing done) for a dq "
      "of the wrong size, non-finite or beyond 1e100.");
  nb::class_<qpik::Layout> layout(module, "Layout",
                                 "Where the parts of a step lie in its record (src/core.h).");
#define QPIK_LAYOUT_BIND(name) layout.def_ro(#name, &qpik::Layout::name);
  QPIK_LAYOUT(QPIK_LAYOUT_BIND)
#undef QPIK_LAYOUT_BIND
  nb::class_<PyPlan>(module, "Plan")
      .def(nb::init<std::uintptr_t, std::uintptr_t>(), nb::arg("model"), nb::arg("data"))
      .def("add_pose", &PyPlan::add_pose)
      .def("add_posture", &PyPlan::add_posture)
      .def("add_com", &PyPlan::add_com)
      .def("add_damping", &PyPlan::add_damping)
      .def("add_relative_pose", &PyPlan::add_relative_pose)
      .def("add_base_heading", &PyPlan::add_base_heading)
      .def("add_joint_position", &PyPlan::add_joint_position)
      .def("add_joint_velocity", &PyPlan::add_joint_velocity)
      .def("add_equality_constraint", &PyPlan::add_equality_constraint)
      .def("add_collision_avoidance", &PyPlan::add_collision_avoidance)
      .def("add_diff_drive", &PyPlan::add_diff_drive)
      .def("set_levels", &PyPlan::set_levels)
      .def("task_rows", &PyPlan::task_rows)
      .def("finish", &PyPlan::finish)
      .def("set_pose_target", &PyPlan::set_pose_target)
      .def("set_relative_pose_target", &PyPlan::set_relative_pose_target)
      .def("set_com_target", &PyPlan::set_com_target)
      .def("set_posture_target", &PyPlan::set_posture_target)
      .def("set_heading_goal", &PyPlan::set_heading_goal)
      .def("step", &PyPlan::step, nb::arg("dt"), nb::arg("damping"),
           nb::arg("adaptive").none())
      .def("solve", &PyPlan::solve)
      .def("daqp_heap_allocations", &PyPlan::daqp_heap_allocations,
           "Allocations DAQP took from the heap because the arena was too small (then grown).");
}
