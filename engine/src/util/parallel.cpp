#include "util/parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#ifdef __linux__
#include <sched.h>
#endif

namespace vkadf {

// The CPUs this process may run on (taskset, a container's cpuset), not all of the machine's
// (std::thread::hardware_concurrency): threads beyond them only take turns. One CPU means no
// workers at all, so a process pinned to one (scripts/fuzz.sh --ci) runs every loop serially.
unsigned hardware_threads() {
#ifdef __linux__
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    if (sched_getaffinity(0, sizeof allowed, &allowed) == 0 && CPU_COUNT(&allowed) > 0)
        return unsigned(CPU_COUNT(&allowed));
#endif
    return std::max(1u, std::thread::hardware_concurrency());
}

namespace {

// The workers of every parallel_for: started once, on first use, and kept, since a build runs
// thousands of loops and starting threads for each cost more than the short ones do. A loop
// is handed to all workers at once; the calling thread works on it too and returns when every
// chunk is done. Loops started from inside a loop (or from several threads at once) run on the
// thread that starts them, so a loop never waits for workers that are busy with another.
class Pool {
public:
    static Pool& get() {
        static Pool pool;
        return pool;
    }

    void run(std::size_t count, std::size_t chunk, const std::function<void(std::size_t, std::size_t)>& body) {
        std::unique_lock<std::mutex> busy(busy_, std::try_to_lock);
        if (inside_loop_ || !busy.owns_lock() || workers_.empty()) {
            serial(count, chunk, body);
            return;
        }
        {
            std::lock_guard<std::mutex> lock(mutex_);
            body_ = &body;
            count_ = count;
            chunk_ = chunk;
            next_ = 0;
            working_ = unsigned(workers_.size());
            ++generation_;
        }
        wake_.notify_all();
        work();
        std::unique_lock<std::mutex> lock(mutex_);
        done_.wait(lock, [&] { return working_ == 0; });
        body_ = nullptr;
    }

private:
    Pool() {
        const unsigned extra = hardware_threads() - 1;
        for (unsigned t = 0; t < extra; ++t) workers_.emplace_back([this] { worker(); });
    }
    ~Pool() {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            stopping_ = true;
        }
        wake_.notify_all();
        for (std::thread& t : workers_) t.join();
    }

    static void serial(std::size_t count, std::size_t chunk,
                       const std::function<void(std::size_t, std::size_t)>& body) {
        for (std::size_t begin = 0; begin < count; begin += chunk) body(begin, std::min(count, begin + chunk));
    }

    // Takes chunks of the current loop until none is left.
    void work() {
        inside_loop_ = true;
        for (;;) {
            const std::size_t begin = next_.fetch_add(chunk_);
            if (begin >= count_) break;
            (*body_)(begin, std::min(count_, begin + chunk_));
        }
        inside_loop_ = false;
    }

    void worker() {
        std::uint64_t seen = 0;
        for (;;) {
            {
                std::unique_lock<std::mutex> lock(mutex_);
                wake_.wait(lock, [&] { return stopping_ || generation_ != seen; });
                if (stopping_) return;
                seen = generation_;
            }
            work();
            std::lock_guard<std::mutex> lock(mutex_);
            if (--working_ == 0) done_.notify_one();
        }
    }

    std::mutex busy_;  // held by the thread whose loop the workers run
    std::mutex mutex_;
    std::condition_variable wake_, done_;
    std::vector<std::thread> workers_;
    const std::function<void(std::size_t, std::size_t)>* body_ = nullptr;
    std::size_t count_ = 0, chunk_ = 1;
    std::atomic<std::size_t> next_{0};
    unsigned working_ = 0;
    std::uint64_t generation_ = 0;
    bool stopping_ = false;
    static thread_local bool inside_loop_;
};

thread_local bool Pool::inside_loop_ = false;

}  // namespace

void parallel_for(std::size_t count, std::size_t chunk, const std::function<void(std::size_t, std::size_t)>& body) {
    if (count == 0) return;
    chunk = std::max<std::size_t>(1, chunk);
    if ((count + chunk - 1) / chunk <= 1) {
        body(0, count);
        return;
    }
    Pool::get().run(count, chunk, body);
}

}  // namespace vkadf
