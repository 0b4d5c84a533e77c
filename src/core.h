// The compiled step: task and limit kernels, the plan that assembles and solves them.
#pragma once

#include <mujoco/mujoco.h>

#include "arena.h"

#include <cfloat>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace qpik {

// An exit flag below this is a non-finite solution of DAQP's exit flag kNonFinite − flag.
constexpr int kNonFinite = -1000;
// The exit flag of a DAQP answer that breaks a row beyond the tolerance of qpik.qp.verification.
constexpr int kUnverified = -2000;

// DAQP's tolerances for one solve: its primal_tol, and its eta_prox, the stationarity at which
// the proximal-point iterations it runs where the Hessian is singular stop (negative: DAQP's
// automatic one, 1e-6).
struct Tolerances {
  double primal;
  double prox_stationarity;
};

// std::fmax and std::fmin inline, where the library's are calls (a humanoid's step makes some
// 300): the same value wherever b is not NaN, signed zeros too (x86's maxsd and minsd, which give
// b where the two compare equal or a is NaN).
inline double larger(double a, double b) { return a > b ? a : b; }
inline double smaller(double a, double b) { return a < b ? a : b; }

// The constants the Python reference path has too: qpik._core exports each (module.cpp), and
// tests/test_compiled.py holds every one equal to its Python twin.
constexpr double kLargest = 1e100;              // _util.validate.LARGEST
constexpr double kOrthonormalTolerance = 1e-6;  // se3.ORTHONORMAL_TOLERANCE
constexpr double kPrimalTolerance = 1e-12;      // qp.backends.daqp: options["primal_tol"]
constexpr double kLevelProxStationarity = 1e-14;  // qp.backends.daqp: level_options["eta_prox"]
constexpr double kMargin = 1e-9;                // qp.hierarchy.MARGIN
constexpr double kRankTolerance = 1e-10;        // qp.hierarchy.RANK_TOLERANCE
constexpr double kFeasibilityTolerance = 1e-9;  // qp.verification.FEASIBILITY_TOLERANCE
constexpr double kWellScaled[] = {1e-6, 1e6};    // qp.driver.WELL_SCALED
constexpr double kColumnScales[] = {1e-8, 1e3};  // qp.conditioning.COLUMN_SCALES
// The unconstrained optimum's pivots (Plan::unconstrained_optimum): qp.backends.daqp's
// UNCONSTRAINED_PIVOT (2 DAQP's zero_tol) and UNCONSTRAINED_SPREAD (0.1 / (2 · 100 ε)).
constexpr double kUnconstrainedPivot = 2e-11;
constexpr double kUnconstrainedSpread = 0.1 / (2 * 100 * DBL_EPSILON);
constexpr int kStallIters = 20;                 // solve.STALL_ITERS
constexpr double kStallFactor = 2.0;            // solve.STALL_FACTOR

// Where a step is evaluated: the model, its data (kinematics current), the timestep [s], and
// the displacement the configuration last integrated (nv; nullptr for none: a fresh or jumped
// configuration, Configuration.previous_dq None).
struct State {
  const mjModel* model;
  mjData* data;
  double dt;
  const double* previous = nullptr;
};

// A body, site or geom (kind an mjtObj) of the model.
struct Frame {
  int kind, id;
  // Its world position (3) and rotation matrix (9, row-major) in the data.
  void pose(const mjData* data, const double** position, const double** rotation) const;
  // Its world Jacobian rows, linear and angular (each 3 x nv).
  void jacobian(const State& state, double* linear, double* angular) const;
  // The DOFs that move it, its Jacobian's nonzero columns: its body's and its ancestors'.
  std::vector<int> dofs(const mjModel* model) const;
};

// The world body's subtree centre-of-mass Jacobian (3 x nv, row-major), mj_jacSubtreeCom's for
// body 0 in O(nv): DOF j moves the subtree of its body b rigidly, so column j is
// (m_b / m_0) (cdof_lin + cdof_ang × (c_b − c_r)), m the subtree masses, c the subtree centres of
// mass, r b's root (where cdof is expressed).
void com_jacobian(const mjModel* model, const mjData* data, double* jacobian);

// The translation (3) and the rotation's quaternion [w, x, y, z] (4, mju_mat2Quat's, as
// se3.transform_and_quaternion makes it) of a 4x4 transform (16, row-major).
void split_transform(const double* transform, double* position, double* quaternion);

// log(R_target Rᵀ) (3) of a target quaternion [w, x, y, z] and a rotation matrix (9, row-major).
void orientation_error(const double* quaternion_target, const double* rotation, double* error);

// J_r⁻¹(φ) (3 x 3, row-major): log(exp(φ) exp(x)) ≈ φ + J_r⁻¹(φ) x.
void right_jacobian_inverse(const double* phi, double* out);

// What a kernel's factory reads: the values its Python class's kernel_parameters(model) gives,
// by name. Each reader throws std::invalid_argument, naming the kernel and the parameter, when it
// is missing, of another type, or (size >= 0) does not hold size values; fail() throws such an
// error with a message of the factory's own.
class Parameters {
 public:
  virtual ~Parameters() = default;
  virtual std::vector<double> doubles(const char* name, int size = -1) const = 0;
  virtual std::vector<int> ints(const char* name, int size = -1) const = 0;
  virtual double number(const char* name) const = 0;
  virtual int integer(const char* name) const = 0;
  virtual bool flag(const char* name) const = 0;
  [[noreturn]] virtual void fail(const std::string& message) const = 0;
};

// A task: error e (size rows) and Jacobian J (size x nv), weighted as Task._weigh does:
// A = W J and b = g W e on the rows of nonzero cost.
class TaskKernel {
 public:
  TaskKernel(std::vector<double> cost, double gain, bool regularizer);
  virtual ~TaskKernel() = default;

  int size() const { return static_cast<int>(cost_.size()); }
  int rows() const { return static_cast<int>(kept_.size()); }
  bool regularizer() const { return regularizer_; }

  // e (size) and J (size x nv, row-major) at the state.
  virtual void error(const State& state, double* error) = 0;
  virtual void jacobian(const State& state, const double* error, double* jacobian) = 0;

  // The target, as its Python class's kernel_target() holds it (size values, row-major); the
  // default takes none. Throws std::invalid_argument for a target of another size.
  virtual void set_target(const double* values, int size);
  // Its goal errors, position [m] and orientation [rad], into errors (its Python class's
  // goal_error, what solve() judges), with e into scratch (size); false: no goal (the default).
  virtual bool goal_error(const State& state, double* scratch, double* errors);

  // New weights (size values), gain and Levenberg-Marquardt scale, as the Python class's setters
  // store them (Task.kernel_tuning); false, and nothing changed, where the rows of nonzero cost
  // would change (the plan's sizes follow them). Throws std::invalid_argument for another size.
  bool tune(const double* cost, int size, double gain, double lm_damping);
  // μ = lm_damping ‖b‖² of this task's b (rows values), added to the step's λ².
  double lm_term(const double* target) const;

  // The columns spans[2r] to spans[2r + 1] (rows() pairs) outside which A's row r is zero at
  // every state: by default all nv, or those from the least to the largest of columns_.
  virtual void spans(int nv, int* spans) const;
  // A (rows x nv) and b (rows) from e and J (scratch of size x nv), on columns_ where set.
  virtual void residual(const State& state, double* error, double* scratch, double* jacobian,
                double* target);
  // √(Σ e_r²) over the rows r in [first, last) of nonzero cost: what solve() judges.
  double weighed_norm(const double* error, int first, int last) const;

 protected:
  // Throws std::invalid_argument unless a target's size is the expected one.
  static void expect_target(int size, int expected);
  // A frame's goal: the weighed norms of e's rows 0-2 and 3-5 (PoseErrorTask.goal_error).
  bool frame_goal_error(const State& state, double* scratch, double* errors);

  std::vector<double> cost_;
  double gain_;
  double lm_damping_ = 0.0;
  bool regularizer_;
  std::vector<int> kept_;  // rows of nonzero cost
  // J's nonzero columns where the kernel knows them (a frame's DOFs), else all nv: residual
  // writes A on these alone and zeroes the rest.
  std::optional<std::vector<int>> columns_;
};

// A limit: bounds on some DOFs, equality rows M dq = v, inequality rows M dq <= v.
class LimitKernel {
 public:
  virtual ~LimitKernel() = default;
  virtual int bounded() const { return 0; }  // DOFs bounded
  virtual const int* dofs() const { return nullptr; }
  virtual int equalities() const { return 0; }
  virtual int inequalities() const { return 0; }  // the most inequality rows of a step
  // How many labels its inequality rows draw from (the Python class's, in its order).
  virtual int inequality_labels() const { return inequalities(); }
  // Each kind a limit does not contribute stays empty (count 0, nothing written).
  virtual void bounds(const State&, double* /*lower*/, double* /*upper*/) {}
  // A limit whose bounds give way to the other limits' box (Limit.yielding_bounds): the plan
  // calls yielding_bounds, not bounds, after every other limit's bounds, with their intersection
  // (box_lower, box_upper: nv each).
  virtual bool yields() const { return false; }
  virtual void yielding_bounds(const State&, const double* /*box_lower*/,
                               const double* /*box_upper*/, double* /*lower*/,
                               double* /*upper*/) {}
  virtual void equality(const State&, double* /*matrix*/, double* /*vector*/) {}
  // This step's inequality rows and each one's label index; returns how many.
  virtual int inequality(const State&, double* /*matrix*/, double* /*vector*/, int* /*labels*/) {
    return 0;
  }
};

// The kernels by name, as qpik.kernels names them: each kernel's file registers its factory
// (QPIK_TASK_KERNEL, QPIK_LIMIT_KERNEL) as the module loads; a name taken twice is kept in
// clashes, and the module refuses to load.
using TaskFactory = std::unique_ptr<TaskKernel> (*)(const Parameters&, const mjModel*);
using LimitFactory = std::unique_ptr<LimitKernel> (*)(const Parameters&, const mjModel*);
template <class Factory>
struct Registry {
  std::map<std::string, Factory> factories;
  std::vector<std::string> clashes;
};
Registry<TaskFactory>& task_kernels();
Registry<LimitFactory>& limit_kernels();

struct KernelRegistrar {
  KernelRegistrar(const char* name, TaskFactory make);
  KernelRegistrar(const char* name, LimitFactory make);
};

// At the end of a kernel's file, in its anonymous namespace: QPIK_TASK_KERNEL("pose", make).
#define QPIK_TASK_KERNEL(name, factory)                    \
  const ::qpik::KernelRegistrar qpik_registered_kernel( \
      name, static_cast<::qpik::TaskFactory>(factory))
#define QPIK_LIMIT_KERNEL(name, factory)                   \
  const ::qpik::KernelRegistrar qpik_registered_kernel( \
      name, static_cast<::qpik::LimitFactory>(factory))

// The record of a step, one list for C++ and Python: Layout's fields, each bound read-only in
// qpik._core.Layout (module.cpp), which qpik/compiled.py reads by attribute. First the sizes:
// nv, the tasks' error rows, their QP rows (of nonzero cost), the equality rows, the most
// inequality rows, the DOFs bounded; then the offsets of the step's parts in the record (set by
// Plan::finish, in this order): dq, the errors, λ, DAQP's exit flag, the bounds, A, b, the
// equality rows and vector, the inequality rows and vector, the multipliers (bounds', then the
// rows'), each limit's own bounds, the step's count of inequality rows and their labels
// (indices into the plan's labels, limit by limit); size is the record's length.
#define QPIK_LAYOUT(X)                                                                          \
  X(nv) X(errors) X(rows) X(equalities) X(inequalities) X(bounded) X(dq) X(error) X(damping)   \
  X(exitflag) X(lower) X(upper) X(jacobian) X(target) X(eq_matrix) X(eq_vector) X(in_matrix)   \
  X(in_vector) X(multipliers) X(own_bounds) X(in_count) X(in_labels) X(size)

struct Layout {
#define QPIK_LAYOUT_FIELD(name) int name = 0;
  QPIK_LAYOUT(QPIK_LAYOUT_FIELD)
#undef QPIK_LAYOUT_FIELD
};

// The step's QP, assembled from the kernels into buffers sized once:
//   min ½‖A dq − b‖² + ½λ²‖dq‖²  s.t.  lower ≤ dq ≤ upper,  M_eq dq = v_eq,  M_in dq ≤ v_in.
class Plan {
 public:
  // previous: the configuration's last integrated displacement (nv, NaN for none), which
  // integrate() writes and the kernels read through State::previous.
  Plan(const mjModel* model, mjData* data, double* previous);
  Plan(const Plan&) = delete;
  Plan& operator=(const Plan&) = delete;

  void add_task(std::unique_ptr<TaskKernel> task) { tasks_.push_back(std::move(task)); }
  // Each task's priority level, 0 the highest, the levels 0, 1, ... each used (by default all
  // at 0: one weighted QP); before finish().
  void set_levels(std::vector<int> levels) { task_levels_ = std::move(levels); }
  void add_limit(std::unique_ptr<LimitKernel> limit) { limits_.push_back(std::move(limit)); }
  void finish();  // sizes every buffer
  TaskKernel& task(int index) { return *tasks_.at(index); }
  int task_count() const { return static_cast<int>(tasks_.size()); }
  const LimitKernel& limit(int index) const { return *limits_.at(index); }
  int limit_count() const { return static_cast<int>(limits_.size()); }
  int levels() const { return static_cast<int>(level_rows_.size()); }

  const Layout& layout() const { return layout_; }
  const mjModel* model() const { return model_; }
  long daqp_heap_allocations() const { return arena_.heap_allocations(); }
  mjData* data() const { return data_; }
  double* previous() const { return previous_; }

  // One step into record (layout().size doubles); returns DAQP's exit flag (>= 1: solved).
  // damping < 0 asks for adaptive damping with (threshold, max, min) = adaptive.
  int step(double dt, double damping, const double* adaptive, double* record);

 private:
  void assemble(const State& state, double damping, const double* adaptive, double* record);
  // The record's QP with the task rows (jacobian, target; spans as solve_reduced's) given, into
  // the record's dq and multipliers.
  int solve_qp(double* record, const double* jacobian, const double* target, const int* spans,
               int rows, const Tolerances& tolerances);
  // spans: each task row's TaskKernel::spans (rows pairs), or nullptr to find its nonzeros.
  int solve_reduced(const double* jacobian, const double* target, const int* spans, int rows,
                    const double* lower, const double* upper, const double* equality,
                    const double* eq_vector, int neq, const double* inequality,
                    const double* in_vector, int nin, int n, double damping,
                    const Tolerances& tolerances, double* x, double* multipliers);
  // The QP that solve_reduced has put into hessian_ (its lower triangle), linear_, qp_lower_,
  // qp_upper_ and matrix_ (n variables, rows inequality rows, no equality rows) solved by its unconstrained optimum
  // into x, where that is DAQP's answer too; false where DAQP must solve it.
  bool unconstrained_optimum(int n, int rows, double* x);
  // The bounds' multipliers that balance the gradient of the QP with task rows (jacobian,
  // target) at the record's dq and row multipliers: at every DOF, or only at the fixed ones.
  void balance_bounds(double* record, const double* jacobian, const double* target, int rows,
                      bool every_dof);

  // Strict priorities (hierarchy.cpp): qpik.qp.hierarchy.strict_qp on the record's QP.
  int solve_levels(double* record);
  // The rows of the given levels gathered into level_jacobian_, level_target_; returns how many.
  int gather_levels(const double* record, int first, int last);
  // Z (nv x r, row-major) into basis_: qpik.qp.hierarchy.free_basis of the first rows of
  // level_jacobian_; returns r.
  int free_basis(const double* record, int rows);
  // Level k's QP in z for Δq = dq + Z z (qpik.qp.hierarchy.reduced_problem), solved; the
  // record's dq and multipliers become the level's (qpik.qp.hierarchy.full_solution).
  int solve_reduced_level(double* record, int level, int size);

  const mjModel* model_;
  mjData* data_;
  double* previous_;
  std::vector<std::unique_ptr<TaskKernel>> tasks_;
  std::vector<std::unique_ptr<LimitKernel>> limits_;
  Layout layout_;
  // Scratch, sized by finish().
  std::vector<double> scratch_, hessian_, linear_, matrix_, qp_upper_, qp_lower_, lam_,
      free_jacobian_, free_target_, free_lower_, free_upper_, free_rows_, free_vectors_, x_,
      factor_, goal_rows_, gram_, residual_, columns_, row_scales_;
  std::vector<int> sense_, free_, labels_, spans_;
  // Strict priorities: each task's level, each level's rows of the stacked A and b, and the
  // buffers of one level's QP in z.
  std::vector<int> task_levels_, upper_dofs_, lower_dofs_;
  std::vector<std::vector<int>> level_rows_;
  std::vector<double> level_jacobian_, level_target_, basis_, reduced_jacobian_, reduced_target_,
      reduced_rows_, reduced_vectors_, free_bounds_, z_;
  Arena arena_;  // DAQP's workspace
};

// Smallest of the min(k, n) singular values of a (k x n) matrix, 0 if empty.
double smallest_singular_value(const double* matrix, int k, int n, double* gram);

}  // namespace qpik

namespace qpik {

// What solve() iterates to: every goal task (TaskKernel::goal_error) within these tolerances.
struct Goals {
  double position_tol = 1e-5, orientation_tol = 1e-5;
};

// Where restarts start: qpos0 with each limited hinge and slide joint at low + (high − low) u,
// u drawn by the caller's generator (draw(k) gives the next k uniforms in [0, 1)).
struct Restarts {
  std::vector<int> qpos;
  std::vector<double> low, high;
  int count = 0;
};

// One attempt's goal errors at its start and after each step (history, 2 each), and where
// whole is set (as qpik.solve answers) each configuration, displacement, step time and record;
// a batch, which answers with the last configuration alone, keeps only that in trajectory:
// every step's record (1.2 kB a Panda step) would stream hundreds of kB a solve through the
// caches.
struct Attempt {
  double score = 0.0;
  bool whole = true;
  std::vector<double> history, trajectory, displacements, times, records;
  int steps() const { return static_cast<int>(history.size() / 2) - 1; }
  void clear() {
    history.clear(), trajectory.clear(), displacements.clear(), times.clear(), records.clear();
  }
};

struct Solution {
  Attempt best;
  int attempts = 0, total_iterations = 0;
  int failed_attempts = 0;  // attempts that ended on a step without a solution
};

// retry(record): a step DAQP did not solve, solved otherwise into its record (dq, multipliers);
// false if it has no solution, which ends the attempt as failed.
template <class Draw, class Retry>
Solution solve(Plan& plan, const Goals& goals, const Restarts& restarts, double dt,
               double damping, const double* adaptive, int max_iters, double deadline,
               Draw&& draw, Retry&& retry);

// Wall time [s] on the clock of Python's time.perf_counter.
double now();

// q ← q ⊕ dq, then kinematics, and previous ← dq: Configuration.integrate.
void integrate(const mjModel* model, mjData* data, const double* dq, double* previous);

// previous ← none (NaN), as Configuration.update does on a jump of q.
void forget_previous(int nv, double* previous);

// Largest position [m] and orientation [rad] goal error over the plan's tasks; scratch holds
// the largest task's error.
void goal_errors(Plan& plan, double* errors, double* scratch);

}  // namespace qpik

#include "solve.h"
