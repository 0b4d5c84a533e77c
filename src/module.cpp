// qpik._core: the compiled step and solve loop, driven by qpik/compiled.py.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#define NPY_TARGET_VERSION NPY_1_24_API_VERSION  // the oldest numpy qpik runs on
#include <numpy/arrayobject.h>     // the hot calls' arrays, read and made without DLPack
#include <numpy/random/bitgen.h>  // bitgen_t: numpy's bit generators in C

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include "core.h"
#include "track.h"

namespace nb = nanobind;

namespace {

using Doubles = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Ints = nb::ndarray<const int, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Array = nb::ndarray<nb::numpy, double>;
using Writable = nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

// The values of value where it is a float64 numpy array in C order, aligned, in native byte
// order and (writable) writeable (size: how many), else nullptr: read and written in place. A
// step's targets and a Stepper's record come this way: nanobind's import of an array (DLPack)
// costs more than a small step's Python around it.
double* numpy_doubles(nb::handle value, npy_intp& size, bool writable = false) {
  if (!PyArray_Check(value.ptr())) return nullptr;
  auto* array = reinterpret_cast<PyArrayObject*>(value.ptr());
  if (PyArray_TYPE(array) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(array) ||
      !(writable ? PyArray_ISCARRAY(array) : PyArray_ISCARRAY_RO(array))) {
    return nullptr;
  }
  size = PyArray_SIZE(array);
  return static_cast<double*>(PyArray_DATA(array));
}

// A float64 numpy array of shape (rows, columns) holding a copy of values in an immutable bytes
// object, as qpik._util.readonly.read_only makes one: neither it nor its writeable flag can be
// set.
nb::object read_only_copy(const double* values, npy_intp rows, npy_intp columns) {
  nb::object bytes = nb::steal(PyBytes_FromStringAndSize(reinterpret_cast<const char*>(values),
                                                         rows * columns * sizeof(double)));
  if (!bytes) throw nb::python_error();
  npy_intp shape[2] = {rows, columns};
  nb::object array = nb::steal(PyArray_New(&PyArray_Type, 2, shape, NPY_DOUBLE, nullptr,
                                           PyBytes_AS_STRING(bytes.ptr()), 0, 0, nullptr));
  if (!array) throw nb::python_error();
  if (PyArray_SetBaseObject(reinterpret_cast<PyArrayObject*>(array.ptr()), bytes.release().ptr()) <
      0) {
    throw nb::python_error();
  }
  return array;
}

std::vector<double> doubles(const Doubles& array) {
  return {array.data(), array.data() + array.shape(0)};
}

std::vector<int> ints(const Ints& array) { return {array.data(), array.data() + array.shape(0)}; }

// A numpy array of shape (rows, columns), or (rows,) when columns < 0, of the first values,
// which it takes over without a copy (its capsule owns the vector): a result handed to Python
// with the GIL held costs no pass over its data.
Array fresh(std::vector<double>&& values, std::size_t rows, long columns = -1) {
  auto* owned = new std::vector<double>(std::move(values));
  if (owned->empty()) owned->push_back(0.0);  // a valid data pointer for an empty array
  nb::capsule owner(owned,
                    [](void* p) noexcept { delete static_cast<std::vector<double>*>(p); });
  if (columns < 0) return Array(owned->data(), {rows}, owner);
  return Array(owned->data(), {rows, static_cast<std::size_t>(columns)}, owner);
}

// Uniforms in [0, 1) from np.random.default_rng(seed), drawn without the GIL: its bit
// generator np.random.PCG64(seed), made at the first draw (the GIL taken for that alone), drawn
// through numpy's C interface as Generator.random() draws, next_double(state) each. A generator
// is never shared between threads, so numpy's lock is not needed; reseed() starts the next
// solve's, and the GIL is taken to drop the last.
class Uniforms {
 public:
  explicit Uniforms(nb::handle seed) : seed_(seed) {}
  Uniforms(const Uniforms&) = delete;
  Uniforms& operator=(const Uniforms&) = delete;
  ~Uniforms() {
    if (generator_.is_valid()) {
      nb::gil_scoped_acquire held;
      generator_.reset();
    }
  }

  void reseed(nb::handle seed) {
    seed_ = seed;
    bitgen_ = nullptr;
  }

  std::vector<double> operator()(std::size_t count) {
    if (bitgen_ == nullptr) {
      nb::gil_scoped_acquire held;
      generator_ = nb::module_::import_("numpy.random").attr("PCG64")(seed_);
      nb::object capsule = generator_.attr("capsule");
      bitgen_ = static_cast<bitgen_t*>(PyCapsule_GetPointer(capsule.ptr(), "BitGenerator"));
      if (bitgen_ == nullptr) throw nb::python_error();
    }
    std::vector<double> uniforms(count);
    for (double& uniform : uniforms) uniform = bitgen_->next_double(bitgen_->state);
    return uniforms;
  }

 private:
  nb::handle seed_;        // an int or None, held by the caller
  nb::object generator_;   // keeps bitgen_ alive
  bitgen_t* bitgen_ = nullptr;
};

// Ctrl-C in a long compiled loop run without the GIL: poll() runs Python's signal handlers (the
// GIL taken for that alone) at most every kInterval seconds and throws what a handler raised
// (KeyboardInterrupt). Python runs its handlers in the main thread only: from any other thread
// poll() finds nothing.
class Interrupts {
 public:
  void poll() {
    const double time = qpik::now();
    if (time < next_) return;
    next_ = time + kInterval;
    nb::gil_scoped_acquire held;
    if (PyErr_CheckSignals() != 0) throw nb::python_error();
  }

 private:
  static constexpr double kInterval = 0.02;
  double next_ = qpik::now() + kInterval;
};

// A kernel's parameters: the dict its Python class's kernel_parameters(model) gave.
class DictParameters final : public qpik::Parameters {
 public:
  DictParameters(std::string kernel, nb::dict values)
      : kernel_(std::move(kernel)), values_(std::move(values)) {}

  std::vector<double> doubles(const char* name, int size) const override {
    std::vector<double> values;
    if (!nb::try_cast(get(name), values)) wrong(name, "a sequence of numbers");
    counted(name, values.size(), size);
    return values;
  }
  std::vector<int> ints(const char* name, int size) const override {
    std::vector<int> values;
    if (!nb::try_cast(get(name), values)) wrong(name, "a sequence of ints");
    counted(name, values.size(), size);
    return values;
  }
  double number(const char* name) const override {
    double value = 0.0;
    if (!nb::try_cast(get(name), value)) wrong(name, "a number");
    return value;
  }
  int integer(const char* name) const override {
    int value = 0;
    if (!nb::try_cast(get(name), value)) wrong(name, "an int");
    return value;
  }
  bool flag(const char* name) const override {
    bool value = false;
    if (!nb::try_cast(get(name), value)) wrong(name, "a bool");
    return value;
  }
  [[noreturn]] void fail(const std::string& message) const override {
    throw std::invalid_argument(kernel_ + ": " + message);
  }

  // Refuses a parameter the factory did not read (a misspelt or stale name on either side).
  void check_all_read() const {
    for (auto item : values_) {
      const std::string name = nb::cast<std::string>(nb::str(item.first));
      if (read_.count(name) == 0) fail("parameter '" + name + "' is not one the kernel reads");
    }
  }

 private:
  nb::handle get(const char* name) const {
    read_.insert(name);
    PyObject* value = PyDict_GetItemString(values_.ptr(), name);  // borrowed
    if (value == nullptr) fail(std::string("parameter '") + name + "' is missing");
    return value;
  }
  [[noreturn]] void wrong(const char* name, const char* expected) const {
    const std::string given = nb::cast<std::string>(nb::repr(get(name)));
    fail(std::string("parameter '") + name + "' must be " + expected + ", got " + given);
  }
  void counted(const char* name, std::size_t count, int size) const {
    if (size >= 0 && count != static_cast<std::size_t>(size)) {
      fail(std::string("parameter '") + name + "' must hold " + std::to_string(size) +
           " values, got " + std::to_string(count));
    }
  }

  std::string kernel_;
  nb::dict values_;
  mutable std::set<std::string> read_;
};

template <class Factory>
Factory find_kernel(const qpik::Registry<Factory>& registry, const std::string& name,
                    const char* what) {
  const auto found = registry.factories.find(name);
  if (found != registry.factories.end()) return found->second;
  std::string names;
  for (const auto& entry : registry.factories) {
    names += (names.empty() ? "'" : ", '") + entry.first + "'";
  }
  throw std::invalid_argument(std::string("no ") + what + " kernel named '" + name +
                              "'; the core has " + names);
}

// A call on a configuration while another runs on it (threads stepping one configuration at
// once): they would share its mjData and buffers; raised as qpik.exceptions.ConcurrentUse.
struct ConcurrentUse : std::runtime_error {
  ConcurrentUse()
      : std::runtime_error(
            "a Configuration must not be stepped, solved, tracked, integrated or updated from "
            "two threads at once (another call on it is running): give each thread its own "
            "Configuration") {}
};

// Marks a configuration's mjData in use by this thread for its scope, ConcurrentUse where it is
// in use already: every plan of one configuration shares its mjData, so the mark is the data's,
// not the plan's. A mark made `again` (the integration, and the Python path's claims) may also
// be made where this thread has the data in use already: a retry the core calls back steps and
// integrates the configuration in Python on the thread of the call. A plan's own calls may not
// (a callback on that thread would overwrite the plan's buffers under the call).
class Entered {
 public:
  explicit Entered(const mjData* data, bool again = false)
      : data_(data), thread_(std::this_thread::get_id()) {
    const std::lock_guard<std::mutex> lock(mutex());
    std::vector<Use>& used = in_use();
    for (const Use& use : used) {
      if (use.first == data && (!again || use.second != thread_)) throw ConcurrentUse();
    }
    used.emplace_back(data, thread_);
  }
  ~Entered() {
    const std::lock_guard<std::mutex> lock(mutex());
    std::vector<Use>& used = in_use();
    used.erase(std::find(used.begin(), used.end(), Use(data_, thread_)));
  }
  Entered(const Entered&) = delete;
  Entered& operator=(const Entered&) = delete;

 private:
  using Use = std::pair<const mjData*, std::thread::id>;
  static std::mutex& mutex() {
    static std::mutex shared;
    return shared;
  }
  static std::vector<Use>& in_use() {  // the data of the calls running now, and their threads
    static std::vector<Use> shared;
    return shared;
  }
  const mjData* data_;
  std::thread::id thread_;
};

// A configuration's mjData in use while Python reads or moves it (Configuration._claimed): a
// core call on it from another thread meanwhile raises ConcurrentUse, as this does where one
// runs.
class Claim {
 public:
  explicit Claim(std::uintptr_t data) : data_(reinterpret_cast<const mjData*>(data)) {}
  void enter() { entered_.emplace(data_, true); }
  void exit(nb::handle, nb::handle, nb::handle) { entered_.reset(); }

 private:
  const mjData* data_;
  std::optional<Entered> entered_;
};

// The plan of one (configuration, tasks, limits): its kernels and buffers. The calls that
// change or read them or the configuration (targets, tuning, steps, solves, tracks) refuse to
// overlap another such call on the same configuration (Entered).
class PyPlan {
 public:
  // previous: the configuration's _previous array (nv), which outlives the plan.
  PyPlan(std::uintptr_t model, std::uintptr_t data, Writable previous)
      : plan_(reinterpret_cast<const mjModel*>(model), reinterpret_cast<mjData*>(data),
              previous.data()) {}

  // The task kernel `name` (qpik.kernels), made from its parameters.
  void add_task(const std::string& name, nb::dict parameters) {
    const qpik::TaskFactory make = find_kernel(qpik::task_kernels(), name, "task");
    DictParameters read("task kernel '" + name + "'", std::move(parameters));
    plan_.add_task(make(read, plan_.model()));
    read.check_all_read();
    task_names_.push_back(name);
  }
  void add_limit(const std::string& name, nb::dict parameters) {
    const qpik::LimitFactory make = find_kernel(qpik::limit_kernels(), name, "limit");
    DictParameters read("limit kernel '" + name + "'", std::move(parameters));
    plan_.add_limit(make(read, plan_.model()));
    read.check_all_read();
  }
  // A limit's DOFs bounded, in the order of its own bounds in the record.
  std::vector<int> limit_dofs(int index) const {
    const qpik::LimitKernel& limit = plan_.limit(index);
    return {limit.dofs(), limit.dofs() + limit.bounded()};
  }
  // How many labels a limit's equality and inequality rows draw from.
  std::pair<int, int> limit_labels(int index) const {
    const qpik::LimitKernel& limit = plan_.limit(index);
    return {limit.equalities(), limit.inequality_labels()};
  }
  // A task's target, as its class's kernel_target() holds it.
  void set_target(int index, nb::handle values) {
    npy_intp size = 0;
    const double* data = numpy_doubles(values, size);
    nb::object converted;  // holds numpy's aligned C-ordered float64 copy of any other array
    if (data == nullptr) {
      converted = nb::module_::import_("numpy").attr("require")(values, "float64", "CA");
      data = numpy_doubles(converted, size);
      if (data == nullptr) throw nb::type_error("a target must be an array of floats");
    }
    const Entered entered(plan_.data());
    qpik::TaskKernel& task = plan_.task(index);
    try {
      task.set_target(data, static_cast<int>(size));
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument("task " + std::to_string(index) + " (kernel '" +
                                  task_names_[index] + "'): " + error.what());
    }
  }

  // A task's new cost (a list of floats), gain and lm_damping (its class's kernel_tuning());
  // false where its rows of nonzero cost would change (the plan must be rebuilt).
  bool tune(int index, const nb::list& cost, double gain, double lm_damping) {
    const Entered entered(plan_.data());
    qpik::TaskKernel& task = plan_.task(index);
    tuned_.resize(cost.size());  // grows to the largest task once
    for (std::size_t i = 0; i < tuned_.size(); ++i) tuned_[i] = nb::cast<double>(cost[i]);
    try {
      return task.tune(tuned_.data(), static_cast<int>(tuned_.size()), gain, lm_damping);
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument("task " + std::to_string(index) + " (kernel '" +
                                  task_names_[index] + "'): " + error.what());
    }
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

  // One step, the GIL released; the record (see Layout) is a fresh array.
  Array step(double dt, double damping, std::optional<Doubles> adaptive) {
    const int size = plan_.layout().size;
    double* record = new double[size];
    nb::capsule owner(record, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    {
      const Entered entered(plan_.data());
      nb::gil_scoped_release released;
      plan_.step(dt, damping, adaptive ? adaptive->data() : nullptr, record);
    }
    return Array(record, {static_cast<std::size_t>(size)}, owner);
  }

  // One step into record (layout().size doubles, the caller's), the GIL released; where DAQP
  // solved it and integrate is set, q ← q ⊕ dq as Configuration.integrate. False where DAQP
  // did not solve it, or its dq is non-finite or beyond 1e100 (then nothing is integrated).
  // record: a Stepper's own array, passed again each step; the last one is held (so its buffer
  // stays valid) and found again by identity, since importing an array is as dear as a small
  // step's Python.
  bool step_integrate(double dt, double damping, std::optional<Doubles> adaptive,
                      nb::handle record, bool integrate) {
    const qpik::Layout& layout = plan_.layout();
    if (!record_.is(record)) {
      npy_intp size = 0;
      double* data = numpy_doubles(record, size, true);  // never a converted copy: it is written
      if (data == nullptr) throw nb::type_error("record must be a writeable float64 array in C order");
      if (size != layout.size) {
        throw std::invalid_argument("record must hold " + std::to_string(layout.size) +
                                    " values, got " + std::to_string(size));
      }
      record_ = nb::borrow(record);
      record_data_ = data;
    }
    double* const values = record_data_;
    const Entered entered(plan_.data());
    nb::gil_scoped_release released;
    if (plan_.step(dt, damping, adaptive ? adaptive->data() : nullptr, values) < 1) {
      return false;
    }
    if (!integrate) return true;
    const double* dq = values + layout.dq;
    for (int i = 0; i < layout.nv; ++i) {
      if (!(std::fabs(dq[i]) <= qpik::kLargest)) return false;  // also NaN
    }
    qpik::integrate(plan_.model(), plan_.data(), dq, plan_.previous());
    return true;
  }

  nb::dict solve(double position_tol, double orientation_tol, const Ints& restart_qpos,
                 const Doubles& restart_low, const Doubles& restart_high, int restarts,
                 double dt, double damping, std::optional<Doubles> adaptive, int max_iters,
                 double deadline, nb::handle seed, nb::callable retry) {
    const qpik::Goals goals{position_tol, orientation_tol};
    qpik::Restarts starts{ints(restart_qpos), doubles(restart_low), doubles(restart_high),
                          restarts};
    Uniforms uniforms(seed);
    const std::size_t size = plan_.layout().size;
    auto solved = [&retry, size](double* record) {  // retry gets the record itself, writable
      nb::gil_scoped_acquire acquired;
      return nb::cast<bool>(retry(nb::ndarray<nb::numpy, double>(record, {size}, nb::handle())));
    };
    std::optional<qpik::Solution> found;
    {
      const Entered entered(plan_.data());
      nb::gil_scoped_release released;
      found.emplace(qpik::solve(plan_, goals, starts, dt, damping,
                                adaptive ? adaptive->data() : nullptr, max_iters, deadline,
                                uniforms, solved));
    }
    qpik::Solution& s = *found;
    const mjModel* m = plan_.model();
    qpik::Attempt& best = s.best;
    const std::size_t steps = best.steps();
    nb::dict result;
    result["score"] = best.score;
    result["attempts"] = s.attempts;
    result["failed_attempts"] = s.failed_attempts;
    result["total_iterations"] = s.total_iterations;
    result["error_history"] = fresh(std::move(best.history), steps + 1, 2);
    result["trajectory"] = fresh(std::move(best.trajectory), steps + 1, m->nq);
    result["displacements"] = fresh(std::move(best.displacements), steps, m->nv);
    result["step_times"] = fresh(std::move(best.times), steps);
    result["records"] = fresh(std::move(best.records), steps, size);
    return result;
  }

  // qpik.track's frames in the core, the GIL released: targets are (task index, its kernel
  // targets (frames, size)); retry(frame) steps and integrates as the Python path does a step
  // DAQP did not solve, and gives which limits bound (it raises where that has no solution).
  nb::dict track(const std::vector<std::pair<int, Matrix>>& targets, int frames,
                 int steps_per_frame, double dt, double damping, std::optional<Doubles> adaptive,
                 nb::callable retry) {
    std::vector<qpik::TaskTargets> rows;
    for (const auto& [task, values] : targets) {
      if (task < 0 || task >= plan_.task_count() || values.shape(0) != std::size_t(frames)) {
        throw std::invalid_argument("track: targets of task " + std::to_string(task) +
                                    " do not fit the plan or the frames");
      }
      rows.push_back({task, values.data(), static_cast<int>(values.shape(1))});
    }
    const int limits = plan_.limit_count();
    auto retried = [&retry, limits](int frame, unsigned char* bound) {
      nb::gil_scoped_acquire acquire;
      const auto marks = nb::cast<std::vector<bool>>(retry(frame));
      for (int i = 0; i < limits && i < static_cast<int>(marks.size()); ++i) {
        if (marks[i]) bound[i] = 1;
      }
    };
    qpik::Track out;
    {
      const Entered entered(plan_.data());
      nb::gil_scoped_release release;
      Interrupts interrupts;
      out = qpik::track(plan_, rows, frames, steps_per_frame, dt, damping,
                        adaptive ? adaptive->data() : nullptr, retried,
                        [&interrupts] { interrupts.poll(); });
    }
    const mjModel* m = plan_.model();
    const std::size_t count = out.bound.size();
    bool* bound = new bool[count ? count : 1];
    std::copy(out.bound.begin(), out.bound.end(), bound);
    nb::capsule owner(bound, [](void* p) noexcept { delete[] static_cast<bool*>(p); });
    nb::dict result;
    result["q"] = fresh(std::move(out.q), frames, m->nq);
    result["dq"] = fresh(std::move(out.dq), frames, m->nv);
    result["errors"] = fresh(std::move(out.errors), frames, plan_.task_count());
    result["bound"] = nb::ndarray<nb::numpy, bool>(
        bound, {static_cast<std::size_t>(frames), static_cast<std::size_t>(limits)}, owner);
    return result;
  }
  qpik::Plan& plan() { return plan_; }

 private:
  qpik::Plan plan_;
  nb::object record_;            // the last record step_integrate wrote into, held
  double* record_data_ = nullptr;  // its values
  std::vector<std::string> task_names_;
  std::vector<double> tuned_;  // the cost tune() copies in
};

// N solves of qpik.solve on threads, a plan each (its own mjData, buffers and retry), the GIL
// released: solve i sets each task targets[j] (N x its kernel target) to row i, starts from
// starts[i] and draws its restarts from np.random.default_rng(seeds[i]) (Uniforms). Each solve's
// answer depends on its own inputs alone, so it is the same on any thread, at any thread count.
nb::dict solve_many(std::vector<PyPlan*> plans, std::vector<nb::callable> retries,
                    std::vector<std::pair<int, Matrix>> targets, const Matrix& starts,
                    double position_tol, double orientation_tol, const Ints& restart_qpos,
                    const Doubles& restart_low, const Doubles& restart_high, int restarts,
                    double dt, double damping, std::optional<Doubles> adaptive, int max_iters,
                    double max_time, const std::vector<nb::object>& seeds) {
  const std::size_t count = starts.shape(0);
  const int nq = static_cast<int>(starts.shape(1));
  if (plans.empty() || plans.size() != retries.size() || seeds.size() != count) {
    throw std::invalid_argument("solve_many: a retry per plan, a seed per solve");
  }
  for (PyPlan* plan : plans) {
    if (plan->plan().model()->nq != nq) throw std::invalid_argument("solve_many: starts of nq");
  }
  for (const auto& [task, values] : targets) {
    if (values.shape(0) != count) throw std::invalid_argument("solve_many: a target per solve");
  }
  const qpik::Goals goals{position_tol, orientation_tol};
  const qpik::Restarts from{ints(restart_qpos), doubles(restart_low), doubles(restart_high),
                            restarts};
  const double* lambdas = adaptive ? adaptive->data() : nullptr;
  std::vector<double> q(count * nq), errors(2 * count), times(count), iterations(count),
      converged(count);
  std::vector<std::unique_ptr<Entered>> entered;  // each plan in use until the solves end
  for (PyPlan* plan : plans) entered.push_back(std::make_unique<Entered>(plan->plan().data()));
  std::atomic<std::size_t> next{0};
  std::vector<std::exception_ptr> failures(plans.size());
  auto work = [&](std::size_t thread) {
    qpik::Plan& plan = plans[thread]->plan();
    const mjModel* model = plan.model();
    mjData* data = plan.data();
    const std::size_t size = plan.layout().size;
    auto retry = [&retries, thread, size](double* record) {
      nb::gil_scoped_acquire held;
      return nb::cast<bool>(retries[thread](Array(record, {size}, nb::handle())));
    };
    qpik::Solution found;  // reused by each solve of this thread
    qpik::Attempt run;
    found.best.whole = run.whole = false;  // the answer is the last configuration
    Uniforms uniforms{nb::handle()};
    std::optional<Interrupts> interrupts;  // the calling thread's: Ctrl-C stops every thread
    if (thread == 0) interrupts.emplace();
    try {
      for (std::size_t i = next++; i < count; i = next++) {
        for (const auto& [task, values] : targets) {
          const std::size_t columns = values.shape(1);
          plan.task(task).set_target(values.data() + i * columns, static_cast<int>(columns));
        }
        mju_copy(data->qpos, starts.data() + i * nq, nq);  // Configuration.update
        qpik::forget_previous(model->nv, plan.previous());
        mj_kinematics(model, data);
        mj_comPos(model, data);
        uniforms.reseed(seeds[i]);
        const double start = qpik::now();
        qpik::solve_into(found, run, plan, goals, from, dt, damping, lambdas, max_iters,
                         start + max_time, uniforms, retry);
        times[i] = qpik::now() - start;
        const qpik::Attempt& best = found.best;
        mju_copy(q.data() + i * nq, data->qpos, nq);
        converged[i] = best.score <= 1.0;
        iterations[i] = best.steps();
        std::copy(best.history.end() - 2, best.history.end(), errors.begin() + 2 * i);
        if (interrupts) interrupts->poll();
      }
    } catch (...) {
      failures[thread] = std::current_exception();
      next = count;  // the other threads stop after their solve
    }
  };
  {
    nb::gil_scoped_release released;
    std::vector<std::thread> others;
    for (std::size_t t = 1; t < plans.size(); ++t) others.emplace_back(work, t);
    work(0);
    for (std::thread& other : others) other.join();
  }
  for (const std::exception_ptr& failure : failures) {
    if (failure) std::rethrow_exception(failure);
  }
  nb::dict result;
  result["q"] = fresh(std::move(q), count, nq);
  result["errors"] = fresh(std::move(errors), count, 2);
  result["time"] = fresh(std::move(times), count);
  result["iterations"] = fresh(std::move(iterations), count);
  result["converged"] = fresh(std::move(converged), count);
  return result;
}

}  // namespace

NB_MODULE(_core, module) {
  nb::register_exception_translator([](const std::exception_ptr& failure, void*) {
    try {
      std::rethrow_exception(failure);
    } catch (const ConcurrentUse& error) {
      const nb::object type = nb::module_::import_("qpik.exceptions").attr("ConcurrentUse");
      PyErr_SetString(type.ptr(), error.what());
    }
  });
  if (_import_array() < 0) throw nb::python_error();  // numpy's C interface
  module.doc() = "qpik's compiled core: the step's kernels, its QP (DAQP) and the solve loop.";
  for (const auto* clashes : {&qpik::task_kernels().clashes, &qpik::limit_kernels().clashes}) {
    if (!clashes->empty()) {
      throw std::runtime_error("two kernels of the core are registered as '" +
                               clashes->front() + "'");
    }
  }
  std::vector<std::string> tasks, limits;
  for (const auto& entry : qpik::task_kernels().factories) tasks.push_back(entry.first);
  for (const auto& entry : qpik::limit_kernels().factories) limits.push_back(entry.first);
  module.attr("TASK_KERNELS") = tasks;
  module.attr("LIMIT_KERNELS") = limits;
  module.attr("MUJOCO_HEADER_VERSION") = mjVERSION_HEADER;
  module.def("mujoco_library_version", [] { return mj_version(); },
             "mj_version() of the libmujoco this extension loaded.");
  module.attr("NON_FINITE") = qpik::kNonFinite;
  module.attr("LARGEST") = qpik::kLargest;
  module.attr("ORTHONORMAL_TOLERANCE") = qpik::kOrthonormalTolerance;
  module.attr("PRIMAL_TOLERANCE") = qpik::kPrimalTolerance;
  module.attr("LEVEL_PROX_STATIONARITY") = qpik::kLevelProxStationarity;
  module.attr("WELL_SCALED") = nb::make_tuple(qpik::kWellScaled[0], qpik::kWellScaled[1]);
  module.attr("COLUMN_SCALES") = nb::make_tuple(qpik::kColumnScales[0], qpik::kColumnScales[1]);
  module.attr("MARGIN") = qpik::kMargin;
  module.attr("RANK_TOLERANCE") = qpik::kRankTolerance;
  module.attr("FEASIBILITY_TOLERANCE") = qpik::kFeasibilityTolerance;
  module.attr("UNCONSTRAINED_PIVOT") = qpik::kUnconstrainedPivot;
  module.attr("UNCONSTRAINED_SPREAD") = qpik::kUnconstrainedSpread;
  module.attr("STALL_ITERS") = qpik::kStallIters;
  module.attr("STALL_FACTOR") = qpik::kStallFactor;
  module.attr("BOUND_TOLERANCE") = qpik::kBoundTolerance;
  module.def(
      "pose_target",
      [](nb::handle value) -> nb::object {
        npy_intp size = 0;
        const double* t = numpy_doubles(value, size);  // else se3.transform checks it
        if (t == nullptr || size != 16 ||
            PyArray_NDIM(reinterpret_cast<PyArrayObject*>(value.ptr())) != 2 ||
            PyArray_DIM(reinterpret_cast<PyArrayObject*>(value.ptr()), 0) != 4) {
          return nb::none();
        }
        for (int k = 0; k < 16; ++k) {
          if (!(std::fabs(t[k]) <= qpik::kLargest)) return nb::none();  // also NaN
        }
        if (t[12] != 0.0 || t[13] != 0.0 || t[14] != 0.0 || t[15] != 1.0) return nb::none();
        // se3.transform's test, in its order of operations: det > 0, columns orthonormal.
        const double a = t[0], b = t[1], c = t[2], d = t[4], e = t[5], f = t[6], g = t[8],
                     h = t[9], i = t[10];
        const double determinant = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
        const double gram[6] = {a * a + d * d + g * g - 1.0, b * b + e * e + h * h - 1.0,
                                c * c + f * f + i * i - 1.0, a * b + d * e + g * h,
                                a * c + d * f + g * i,       b * c + e * f + h * i};
        double largest = 0.0;
        for (double x : gram) largest = std::fmax(largest, std::fabs(x));
        if (determinant <= 0.0 || largest > qpik::kOrthonormalTolerance) return nb::none();
        return read_only_copy(t, 4, 4);
      },
      nb::arg("value").none(),
      "A read-only copy of value where it is a float64 C-ordered 4x4 numpy array that passes "
      "se3.transform's checks; None otherwise.");
  module.def(
      "integrate",
      [](std::uintptr_t model, std::uintptr_t data, const Doubles& dq, Writable previous) {
        const mjModel* m = reinterpret_cast<const mjModel*>(model);
        if (static_cast<int>(dq.shape(0)) != m->nv) return false;
        if (static_cast<int>(previous.shape(0)) != m->nv) return false;
        for (std::size_t i = 0; i < dq.shape(0); ++i) {
          if (!(std::fabs(dq.data()[i]) <= qpik::kLargest)) return false;  // also NaN
        }
        mjData* d = reinterpret_cast<mjData*>(data);
        const Entered entered(d, true);
        qpik::integrate(m, d, dq.data(), previous.data());
        return true;
      },
      nb::arg("model"), nb::arg("data"), nb::arg("dq"), nb::arg("previous"),
      "q ← q ⊕ dq and kinematics, and previous ← dq, as Configuration.integrate; False "
      "(nothing done) for a dq or previous of the wrong size, or a dq non-finite or beyond "
      "1e100; ConcurrentUse where another thread's call on the configuration runs.");
  nb::class_<Claim>(module, "Claim",
                    "A context in which this thread reads or moves a configuration (its "
                    "mjData's address) in Python: ConcurrentUse on entering where another "
                    "thread's call on it runs, and for another thread's call on it until the "
                    "context ends.")
      .def(nb::init<std::uintptr_t>(), nb::arg("data"))
      .def("__enter__", &Claim::enter)
      .def("__exit__", &Claim::exit, nb::arg("type").none(), nb::arg("value").none(),
           nb::arg("traceback").none());
  nb::class_<qpik::Layout> layout(module, "Layout",
                                 "Where the parts of a step lie in its record (src/core.h).");
#define QPIK_LAYOUT_BIND(name) layout.def_ro(#name, &qpik::Layout::name);
  QPIK_LAYOUT(QPIK_LAYOUT_BIND)
#undef QPIK_LAYOUT_BIND
  nb::class_<PyPlan>(module, "Plan")
      .def(nb::init<std::uintptr_t, std::uintptr_t, Writable>(), nb::arg("model"),
           nb::arg("data"), nb::arg("previous"))
      .def("add_task", &PyPlan::add_task, nb::arg("name"), nb::arg("parameters"),
           "Adds the task kernel `name`, made from its class's kernel_parameters(model).")
      .def("add_limit", &PyPlan::add_limit, nb::arg("name"), nb::arg("parameters"),
           "Adds the limit kernel `name`, made from its class's kernel_parameters(model).")
      .def("limit_dofs", &PyPlan::limit_dofs, nb::arg("index"),
           "The DOFs a limit bounds, in the order of its bounds in the record.")
      .def("limit_labels", &PyPlan::limit_labels, nb::arg("index"),
           "How many labels a limit's equality and inequality rows draw from.")
      .def("set_levels", &PyPlan::set_levels, nb::arg("levels"))
      .def("task_rows", &PyPlan::task_rows)
      .def("finish", &PyPlan::finish)
      .def("set_target", &PyPlan::set_target, nb::arg("index"), nb::arg("values"),
           "Copies a task's target (its class's kernel_target()) into its kernel.")
      .def("tune", &PyPlan::tune, nb::arg("index"), nb::arg("cost"), nb::arg("gain"),
           nb::arg("lm_damping"),
           "A task's new cost, gain and lm_damping (its class's kernel_tuning()); False where its "
           "rows of nonzero cost would change, and then the plan must be rebuilt.")
      .def("step", &PyPlan::step, nb::arg("dt"), nb::arg("damping"),
           nb::arg("adaptive").none())
      .def("solve", &PyPlan::solve, nb::arg("position_tol"), nb::arg("orientation_tol"),
           nb::arg("restart_qpos"), nb::arg("restart_low"), nb::arg("restart_high"),
           nb::arg("restarts"), nb::arg("dt"), nb::arg("damping"), nb::arg("adaptive").none(),
           nb::arg("max_iters"), nb::arg("deadline"), nb::arg("seed").none(), nb::arg("retry"),
           "qpik.solve's loop, its restarts drawn from np.random.default_rng(seed).")
      .def("daqp_heap_allocations", &PyPlan::daqp_heap_allocations,
           "Allocations DAQP took from the heap because the arena was too small (then grown).")
      .def("step_integrate", &PyPlan::step_integrate, nb::arg("dt"), nb::arg("damping"),
           nb::arg("adaptive").none(), nb::arg("record"), nb::arg("integrate"),
           "One step into record (layout.size values) and, where DAQP solved it and integrate "
           "is set, q <- q + dq as Configuration.integrate; False (nothing integrated) where "
           "DAQP did not solve it or its dq is not finite.")
      .def("track", &PyPlan::track, nb::arg("targets"), nb::arg("frames"),
           nb::arg("steps_per_frame"), nb::arg("dt"), nb::arg("damping"),
           nb::arg("adaptive").none(), nb::arg("retry"),
           "qpik.track's frames, the GIL released: q, dq (of each frame's last step) and the "
           "tasks' error norms after each frame, and which limits bound in it.");
  module.def("solve_many", &solve_many, nb::arg("plans"), nb::arg("retries"),
             nb::arg("targets"), nb::arg("starts"), nb::arg("position_tol"),
             nb::arg("orientation_tol"), nb::arg("restart_qpos"), nb::arg("restart_low"),
             nb::arg("restart_high"), nb::arg("restarts"), nb::arg("dt"), nb::arg("damping"),
             nb::arg("adaptive").none(), nb::arg("max_iters"), nb::arg("max_time"),
             nb::arg("seeds"),
             "N solves of Plan.solve, one thread per plan, the GIL released: solve i with each "
             "(task, targets) pair's row i as that task's target, from starts[i], drawing from "
             "np.random.default_rng(seeds[i]) (an int or None); a dict of q (N x nq), errors "
             "(N x 2), time, iterations and converged (N each).");
  module.def(
      "uniforms",
      [](nb::handle seed, std::size_t count) {
        Uniforms uniforms(seed);
        return fresh(uniforms(count), count);
      },
      nb::arg("seed").none(), nb::arg("count"),
      "The first count uniforms a solve's restarts draw for seed (an int, None or a "
      "np.random.SeedSequence): np.random.default_rng(seed).random(count).");
}
