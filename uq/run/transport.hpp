// Realizations across processes. MPI is confined to transport_mpi.cpp; a plain process
// (not started by mpirun) gets the serial transport and never initialises MPI.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <vector>

namespace rftdem::uq {

class Transport {
  public:
    virtual ~Transport() = default;
    virtual int rank() const = 0;
    virtual int size() const = 0;
    // Rank 0's bytes replace everyone's.
    virtual void broadcast(std::vector<char>& bytes) = 0;
    // Non-root ranks: one message to rank 0.
    virtual void send_to_root(const std::vector<char>& bytes) = 0;
    // Rank 0: a message from any rank if one is waiting (non-blocking).
    virtual bool try_receive(std::vector<char>& bytes) = 0;
    virtual void barrier() = 0;
    // A counter shared by every rank, for handing out work to whichever rank asks first.
    // reset_counter() is collective (every rank calls it) and sets it to 0 after every
    // rank's earlier fetch_add() has completed; fetch_add(n) adds n and returns the value
    // before, atomically across ranks. Main thread only, like every call here.
    virtual void reset_counter() = 0;
    virtual std::int64_t fetch_add(std::int64_t n) = 0;
    // Stops every rank (after a fatal error on one of them).
    [[noreturn]] virtual void abort(int code) = 0;
};

// One process alone: rank 0 of 1, nothing to send or receive.
class SerialTransport final : public Transport {
  public:
    int rank() const override { return 0; }
    int size() const override { return 1; }
    void broadcast(std::vector<char>&) override {}
    void send_to_root(const std::vector<char>&) override {
        throw std::logic_error("serial transport: nothing to send to");
    }
    bool try_receive(std::vector<char>&) override { return false; }
    void barrier() override {}
    void reset_counter() override { counter_ = 0; }
    std::int64_t fetch_add(std::int64_t n) override {
        const std::int64_t before = counter_;
        counter_ += n;
        return before;
    }
    [[noreturn]] void abort(int code) override { std::exit(code); }

  private:
    std::int64_t counter_ = 0;
};

// MPI when the process was started by mpirun/mpiexec (and the world has more than one
// rank), else serial.
std::unique_ptr<Transport> make_transport(int& argc, char**& argv);
// True if the environment says we run under an MPI launcher.
bool launched_by_mpi();

}  // namespace rftdem::uq
