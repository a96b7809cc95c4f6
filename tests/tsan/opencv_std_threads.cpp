// Linked into every executable of a -DHDPV_TSAN=ON build (CMakeLists.txt):
// replaces OpenCV's cv::parallel_for_ backend, which is Debian's libtbb
// (uninstrumented: ThreadSanitizer cannot see its hand-off between the calling
// thread and the workers and would report every parallel loop body as racing
// with the code before and after the loop), by a small pool of std::threads
// whose synchronisation (std::mutex, std::condition_variable, std::atomic) is
// instrumented. Races between the bodies of one loop, or between a body and
// another thread, are still reported. Not part of any other build.
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/core/parallel/parallel_backend.hpp>
#include <thread>
#include <vector>

namespace {

thread_local int t_thread_num = 0;    // 0: a caller, 1..n: pool workers
thread_local bool t_in_loop = false;  // nested parallel_for_ runs serially

class StdThreadsBackend final : public cv::parallel::ParallelForAPI {
 public:
  explicit StdThreadsBackend(int workers) {
    for (int i = 0; i < workers; ++i) threads_.emplace_back([this, i] { Work(i + 1); });
    for (auto& t : threads_) t.detach();  // never joined: the backend lives until exit
  }

  void parallel_for(int tasks, FN_parallel_for_body_cb_t body, void* data) override {
    std::unique_lock<std::mutex> call(call_mutex_, std::try_to_lock);
    if (tasks <= 1 || t_in_loop || !call.owns_lock()) {
      RunSerially(tasks, body, data);
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      body_ = body;
      data_ = data;
      tasks_ = tasks;
      next_.store(0);
      busy_ = static_cast<int>(threads_.size());
      ++generation_;
    }
    wake_.notify_all();
    t_in_loop = true;
    RunTasks();
    t_in_loop = false;
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, [this] { return busy_ == 0; });
  }

  int getThreadNum() const override { return t_thread_num; }
  int getNumThreads() const override { return static_cast<int>(threads_.size()) + 1; }
  int setNumThreads(int) override { return getNumThreads(); }
  const char* getName() const override { return "hdpv-tsan-std-threads"; }

 private:
  static void RunSerially(int tasks, FN_parallel_for_body_cb_t body, void* data) {
    const bool outer = t_in_loop;
    t_in_loop = true;
    body(0, tasks, data);
    t_in_loop = outer;
  }

  void RunTasks() {
    for (int i = next_.fetch_add(1); i < tasks_; i = next_.fetch_add(1)) body_(i, i + 1, data_);
  }

  void Work(int num) {
    t_thread_num = num;
    t_in_loop = true;
    unsigned seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [&] { return generation_ != seen; });
        seen = generation_;
      }
      RunTasks();
      std::lock_guard<std::mutex> lock(mutex_);
      if (--busy_ == 0) done_.notify_one();
    }
  }

  std::vector<std::thread> threads_;
  std::mutex call_mutex_;  // one loop at a time; a concurrent caller runs its loop itself
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  unsigned generation_ = 0;
  int busy_ = 0;
  FN_parallel_for_body_cb_t body_ = nullptr;
  void* data_ = nullptr;
  int tasks_ = 0;
  std::atomic<int> next_{0};
};

const bool kInstalled = [] {
  const int workers = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) - 1);
  static auto* backend = new StdThreadsBackend(workers);  // intentionally never destroyed
  cv::parallel::setParallelForBackend(
      std::shared_ptr<cv::parallel::ParallelForAPI>(backend, [](cv::parallel::ParallelForAPI*) {}), false);
  return true;
}();

}  // namespace
