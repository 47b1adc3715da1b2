// Benchmark: setup, per-draw time, peak memory and measured errors of each field method
// on N uniform points in the 2 mm cube, per SOF. Each case runs in a forked child so its
// peak resident memory (wait4 ru_maxrss) is its own.
//   bench_field [--n 2000,10000,28844] [--sof 5e-5,1e-4,...] [--methods auto,cholesky,...]
//               [--kernel gaussian] [--draws 20] [--normalize] [--timeout 120]
//               [--packing FILE]  (ball centres of a dem packing cache instead of uniform points)
#include "field/points.hpp"
#include "field/sampler.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

using namespace rftdem::field;

namespace {
template <class T>
std::vector<T> parse_list(const char* text) {
    std::vector<T> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        std::stringstream is(item);
        T v;
        is >> v;
        out.push_back(v);
    }
    return out;
}

// Ball centres of a DEM packing cache: the trailing 4 n doubles of the file are x, y, z
// and radius (dem/packing.cpp's layout; the bench reads it raw so field/ stays free of dem/).
PointSet packing_points(const std::string& file, std::size_t n) {
    std::FILE* f = std::fopen(file.c_str(), "rb");
    if (!f) throw std::runtime_error("cannot open packing file " + file);
    std::fseek(f, 0, SEEK_END);
    const long size = std::ftell(f);
    const long offset = size - static_cast<long>(4 * n * sizeof(double));
    if (offset < 0) throw std::runtime_error("packing file too small for n = " + std::to_string(n));
    std::fseek(f, offset, SEEK_SET);
    PointSet p;
    for (auto* v : {&p.x, &p.y, &p.z}) {
        v->resize(n);
        if (std::fread(v->data(), sizeof(double), n, f) != n)
            throw std::runtime_error("short read in " + file);
    }
    std::fclose(f);
    return p;
}

std::string packing_file;

std::string jitter_text(double jitter) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "j=%.0e", jitter);
    return buf;
}

void run_case(std::size_t n, double sof, const std::string& method, const std::string& kernel,
              int draws, bool normalize, int fd) {
    const PointSet points =
        packing_file.empty() ? uniform_cube_points(n, 2e-3, 2026) : packing_points(packing_file, n);
    SamplerSettings settings;
    settings.method = method;
    settings.normalize_variance = normalize;
    std::string line;
    try {
        const auto sampler = make_sampler(points, isotropic(kernel, sof), settings);
        std::vector<double> field(n);
        const auto t0 = std::chrono::steady_clock::now();
        for (int r = 0; r < draws; ++r) sampler->draw(1, r, 0, field);
        const double per_draw =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / draws;
        const SamplerReport& r = sampler->report();
        char buf[1024];
        std::snprintf(
            buf, sizeof buf,
            "| %zu | %.3g | %s | %s | %.2f | %.2f | %.4f | %s | %.2e | %.2e | %.2e | %.2f | %s |",
            n, sof, method.c_str(), r.method.c_str(), r.setup_seconds, r.total_seconds, per_draw,
            r.modes ? std::to_string(r.modes).c_str()
                    : (r.neighbours ? ("m=" + std::to_string(r.neighbours)).c_str()
                                    : jitter_text(r.jitter).c_str()),
            r.mean_variance_error, r.max_pointwise_variance_error, r.max_correlation_error,
            r.error_seconds, r.reason.c_str());
        line = buf;
    } catch (const std::exception& e) {
        char buf[1024];
        std::snprintf(buf, sizeof buf, "| %zu | %.3g | %s | failed | | | | | | | | | %s |", n, sof,
                      method.c_str(), e.what());
        line = buf;
    }
    if (write(fd, line.data(), line.size()) < 0) std::perror("write");
}
}  // namespace

int main(int argc, char** argv) {
    std::vector<std::size_t> ns{2000, 10000, 28844};
    std::vector<double> sofs{5e-5, 1e-4, 3e-4, 5e-4, 1e-3, 5e-3};
    std::vector<std::string> methods{"auto"};
    std::string kernel = "gaussian";
    int draws = 20;
    bool normalize = false;
    unsigned timeout_s = 120;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--n" && i + 1 < argc)
            ns = parse_list<std::size_t>(argv[++i]);
        else if (a == "--sof" && i + 1 < argc)
            sofs = parse_list<double>(argv[++i]);
        else if (a == "--methods" && i + 1 < argc)
            methods = parse_list<std::string>(argv[++i]);
        else if (a == "--kernel" && i + 1 < argc)
            kernel = argv[++i];
        else if (a == "--draws" && i + 1 < argc)
            draws = std::atoi(argv[++i]);
        else if (a == "--normalize")
            normalize = true;
        else if (a == "--packing" && i + 1 < argc)
            packing_file = argv[++i];
        else if (a == "--timeout" && i + 1 < argc)
            timeout_s = static_cast<unsigned>(std::atoi(argv[++i]));
        else {
            std::fprintf(stderr, "unknown argument %s\n", argv[i]);
            return 2;
        }
    }
    if (!packing_file.empty()) {
        const PointSet p = packing_points(packing_file, ns.back());
        const BoundingBox b = bounding_box(p);
        std::printf(
            "points: ball centres from %s, box [%.3g, %.3g] x [%.3g, %.3g] x [%.3g, %.3g] m\n\n",
            packing_file.c_str(), b.lo[0], b.hi[0], b.lo[1], b.hi[1], b.lo[2], b.hi[2]);
    } else {
        std::printf("points: uniform in the 2 mm cube (seed 2026)\n\n");
    }
    std::printf(
        "| N | SOF m | asked | method | setup s | total s | s/draw | modes/m/jitter | mean var err "
        "| max var err | "
        "max corr err | error check s | peak RSS MiB | detail |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (std::size_t n : ns)
        for (double sof : sofs)
            for (const std::string& method : methods) {
                int pipefd[2];
                if (pipe(pipefd) != 0) return 1;
                const pid_t child = fork();
                if (child == 0) {
                    close(pipefd[0]);
                    alarm(timeout_s);  // a case that runs longer is killed and reported as such
                    run_case(n, sof, method, kernel, draws, normalize, pipefd[1]);
                    close(pipefd[1]);
                    _exit(0);
                }
                close(pipefd[1]);
                std::string text;
                char buf[4096];
                ssize_t got;
                while ((got = read(pipefd[0], buf, sizeof buf)) > 0)
                    text.append(buf, static_cast<std::size_t>(got));
                close(pipefd[0]);
                int status = 0;
                struct rusage usage {};
                wait4(child, &status, 0, &usage);
                // Splice the peak RSS in before the detail column.
                const auto cut = text.rfind(" | ");
                const std::string rss = std::to_string(usage.ru_maxrss / 1024);
                if (cut != std::string::npos && !text.empty())
                    std::printf("%s | %s%s\n", text.substr(0, cut).c_str(), rss.c_str(),
                                text.substr(cut).c_str());
                else
                    std::printf("| %zu | %.0e | %s | %s |\n", n, sof, method.c_str(),
                                WIFSIGNALED(status) && WTERMSIG(status) == SIGALRM
                                    ? ("killed after " + std::to_string(timeout_s) + " s").c_str()
                                    : ("crashed, status " + std::to_string(status)).c_str());
                std::fflush(stdout);
            }
}
