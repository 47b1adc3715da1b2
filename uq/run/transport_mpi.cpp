#include <mpi.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "uq/run/transport.hpp"

namespace rftdem::uq {
namespace {

constexpr int kRecordTag = 17;

class MpiTransport final : public Transport {
  public:
    MpiTransport(int& argc, char**& argv) {
        int provided = 0;
        // Only the main thread of each rank calls MPI (worker threads never do).
        MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
        MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
        MPI_Comm_size(MPI_COMM_WORLD, &size_);
    }
    ~MpiTransport() override {
        if (counter_window_ != MPI_WIN_NULL) MPI_Win_free(&counter_window_);
        MPI_Finalize();
    }
    int rank() const override { return rank_; }
    int size() const override { return size_; }
    void broadcast(std::vector<char>& bytes) override {
        unsigned long long n = bytes.size();
        MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
        bytes.resize(n);
        if (n) MPI_Bcast(bytes.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
    }
    void send_to_root(const std::vector<char>& bytes) override {
        MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_CHAR, 0, kRecordTag,
                 MPI_COMM_WORLD);
    }
    bool try_receive(std::vector<char>& bytes) override {
        int flag = 0;
        MPI_Status status;
        MPI_Iprobe(MPI_ANY_SOURCE, kRecordTag, MPI_COMM_WORLD, &flag, &status);
        if (!flag) return false;
        int count = 0;
        MPI_Get_count(&status, MPI_CHAR, &count);
        bytes.resize(static_cast<std::size_t>(count));
        MPI_Recv(bytes.data(), count, MPI_CHAR, status.MPI_SOURCE, kRecordTag, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE);
        return true;
    }
    void barrier() override { MPI_Barrier(MPI_COMM_WORLD); }
    // The counter lives in a one-sided window on rank 0 (passive target: rank 0 takes no part
    // in a fetch, which MPI_Fetch_and_op makes atomic). Made at the first reset, a collective.
    void reset_counter() override {
        if (counter_window_ == MPI_WIN_NULL) {
            const MPI_Aint bytes = rank_ == 0 ? sizeof(std::int64_t) : 0;
            MPI_Win_allocate(bytes, sizeof(std::int64_t), MPI_INFO_NULL, MPI_COMM_WORLD,
                             &counter_memory_, &counter_window_);
        }
        MPI_Barrier(MPI_COMM_WORLD);  // every rank's fetches before this have completed
        if (rank_ == 0) {
            const std::int64_t zero = 0;
            MPI_Win_lock(MPI_LOCK_EXCLUSIVE, 0, 0, counter_window_);
            MPI_Accumulate(&zero, 1, MPI_INT64_T, 0, 0, 1, MPI_INT64_T, MPI_REPLACE,
                           counter_window_);
            MPI_Win_unlock(0, counter_window_);
        }
        MPI_Barrier(MPI_COMM_WORLD);  // and no fetch after this one sees the old value
    }
    std::int64_t fetch_add(std::int64_t n) override {
        if (counter_window_ == MPI_WIN_NULL)
            throw std::logic_error("MPI transport: fetch_add before reset_counter");
        std::int64_t before = 0;
        MPI_Win_lock(MPI_LOCK_SHARED, 0, 0, counter_window_);
        MPI_Fetch_and_op(&n, &before, MPI_INT64_T, 0, 0, MPI_SUM, counter_window_);
        MPI_Win_unlock(0, counter_window_);
        return before;
    }
    [[noreturn]] void abort(int code) override {
        MPI_Abort(MPI_COMM_WORLD, code);
        std::exit(code);
    }

  private:
    int rank_ = 0, size_ = 1;
    MPI_Win counter_window_ = MPI_WIN_NULL;
    std::int64_t* counter_memory_ = nullptr;
};

}  // namespace

bool launched_by_mpi() {
    for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
        if (std::getenv(var)) return true;
    return false;
}

std::unique_ptr<Transport> make_transport(int& argc, char**& argv) {
    if (!launched_by_mpi()) return std::make_unique<SerialTransport>();
    return std::make_unique<MpiTransport>(argc, argv);
}

}  // namespace rftdem::uq
