// The transport's shared counter under MPI (run by CTest with mpiexec and 3 ranks): every
// rank takes values until the counter passes N, at its own uneven pace; rank 0 checks that
// every value below N went to exactly one rank, that a fast rank took more than a slow one
// (work goes to whoever is free), and that after a reset the counter starts again from 0.
// Exits 0 on success, 1 with the reason otherwise.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "uq/run/transport.hpp"

namespace {

// One round: values taken by this rank until the counter passes n, rank r pausing r ms after
// each (so rank 0 is the fastest).
std::vector<std::int64_t> take_all(rftdem::uq::Transport& net, std::int64_t n) {
    std::vector<std::int64_t> mine;
    while (true) {
        const std::int64_t k = net.fetch_add(1);
        if (k >= n) return mine;
        mine.push_back(k);
        std::this_thread::sleep_for(std::chrono::milliseconds(net.rank()));
    }
}

}  // namespace

int main(int argc, char** argv) {
    auto net = rftdem::uq::make_transport(argc, argv);
    if (net->size() < 2) {
        std::fprintf(stderr, "mpi_counter: run it under mpiexec with 2 or more ranks\n");
        return 1;
    }
    constexpr std::int64_t kN = 300;
    std::string failure;
    for (int round = 0; round < 2; ++round) {
        net->reset_counter();
        const std::vector<std::int64_t> mine = take_all(*net, kN);
        // every rank's values to rank 0: a message each, then the counts
        std::vector<std::vector<std::int64_t>> taken(static_cast<std::size_t>(net->size()));
        if (net->rank() != 0) {
            std::vector<char> bytes(mine.size() * sizeof(std::int64_t) + sizeof(int));
            const int rank = net->rank();
            std::memcpy(bytes.data(), &rank, sizeof(int));
            if (!mine.empty())
                std::memcpy(bytes.data() + sizeof(int), mine.data(),
                            mine.size() * sizeof(std::int64_t));
            net->send_to_root(bytes);
        } else {
            taken[0] = mine;
            for (int got = 1; got < net->size();) {
                std::vector<char> bytes;
                if (!net->try_receive(bytes)) continue;
                int rank = 0;
                std::memcpy(&rank, bytes.data(), sizeof(int));
                auto& v = taken[static_cast<std::size_t>(rank)];
                v.resize((bytes.size() - sizeof(int)) / sizeof(std::int64_t));
                if (!v.empty())
                    std::memcpy(v.data(), bytes.data() + sizeof(int),
                                v.size() * sizeof(std::int64_t));
                ++got;
            }
            std::vector<int> times(kN, 0);
            for (const auto& v : taken)
                for (std::int64_t k : v)
                    if (k < 0 || k >= kN)
                        failure = "a value outside [0, N): " + std::to_string(k);
                    else
                        ++times[static_cast<std::size_t>(k)];
            for (std::int64_t k = 0; k < kN && failure.empty(); ++k)
                if (times[static_cast<std::size_t>(k)] != 1)
                    failure = "value " + std::to_string(k) + " taken " +
                              std::to_string(times[static_cast<std::size_t>(k)]) + " times";
            // rank 0 pauses 0 ms a value, the last rank size-1 ms: the fast one takes more
            if (failure.empty() && taken.front().size() <= taken.back().size())
                failure = "the fastest rank took " + std::to_string(taken.front().size()) +
                          " values, the slowest " + std::to_string(taken.back().size());
            std::printf("round %d:", round);
            for (const auto& v : taken) std::printf(" %zu", v.size());
            std::printf(" values per rank\n");
        }
        net->barrier();
    }
    std::vector<char> verdict(failure.begin(), failure.end());
    net->broadcast(verdict);
    if (!verdict.empty()) {
        if (net->rank() == 0) std::fprintf(stderr, "mpi_counter: %s\n", failure.c_str());
        return 1;
    }
    return 0;
}
