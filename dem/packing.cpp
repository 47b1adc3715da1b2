#include "dem/packing.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <random>
#include <stdexcept>
#include <system_error>

namespace rftdem::dem {

namespace {

// Working units: lengths in mean radii, frictionless harmonic contacts of unit
// stiffness, unit masses. Only the final geometry matters, so the relaxation is
// energy minimisation by FIRE (Bitzek et al., PRL 97, 170201, 2006): the same
// end state as damped cycling with frictionless contacts, in far fewer cycles.
class PeriodicPacking {
  public:
    PeriodicPacking(std::vector<double> r, double side) : r_(std::move(r)), side_(side) {
        const std::size_t n = r_.size();
        x_.resize(n);
        y_.resize(n);
        z_.resize(n);
        vx_.assign(n, 0);
        vy_.assign(n, 0);
        vz_.assign(n, 0);
        fx_.assign(n, 0);
        fy_.assign(n, 0);
        fz_.assign(n, 0);
        rmax_ = *std::max_element(r_.begin(), r_.end());
    }
    std::vector<double>& x() { return x_; }
    std::vector<double>& y() { return y_; }
    std::vector<double>& z() { return z_; }
    double side() const { return side_; }

    void scale_cell(double g) {
        side_ *= g;
        for (std::size_t i = 0; i < r_.size(); ++i) {
            x_[i] *= g;
            y_[i] *= g;
            z_[i] *= g;
        }
        list_valid_ = false;
    }

    struct Stats {
        double mean_overlap = 0, max_overlap = 0, mean_contact_force = 0, mean_unbalanced = 0,
               max_unbalanced = 0;
        std::size_t contacts = 0;
        double overlap_volume = 0;
    };

    // FIRE minimisation until the unbalanced force ratio falls below tol or max_iter.
    int relax(double tol, int max_iter) {
        double dt = 0.05, alpha = 0.1;
        const double dt_max = 0.3, alpha0 = 0.1;
        int since_negative = 0, it = 0;
        const std::size_t n = r_.size();
        std::fill(vx_.begin(), vx_.end(), 0.0);
        std::fill(vy_.begin(), vy_.end(), 0.0);
        std::fill(vz_.begin(), vz_.end(), 0.0);
        compute_forces();
        for (; it < max_iter; ++it) {
            if (it % 50 == 0) {
                const Stats s = stats();
                if (s.contacts == 0 || s.mean_unbalanced < tol * s.mean_contact_force) break;
            }
            // FIRE mixing and power check
            double p = 0, vv = 0, ff = 0;
            for (std::size_t i = 0; i < n; ++i) {
                p += fx_[i] * vx_[i] + fy_[i] * vy_[i] + fz_[i] * vz_[i];
                vv += vx_[i] * vx_[i] + vy_[i] * vy_[i] + vz_[i] * vz_[i];
                ff += fx_[i] * fx_[i] + fy_[i] * fy_[i] + fz_[i] * fz_[i];
            }
            if (p > 0) {
                const double mix = ff > 0 ? alpha * std::sqrt(vv / ff) : 0.0;
                for (std::size_t i = 0; i < n; ++i) {
                    vx_[i] = (1 - alpha) * vx_[i] + mix * fx_[i];
                    vy_[i] = (1 - alpha) * vy_[i] + mix * fy_[i];
                    vz_[i] = (1 - alpha) * vz_[i] + mix * fz_[i];
                }
                if (++since_negative > 5) {
                    dt = std::min(dt * 1.1, dt_max);
                    alpha *= 0.99;
                }
            } else {
                dt *= 0.5;
                alpha = alpha0;
                since_negative = 0;
                std::fill(vx_.begin(), vx_.end(), 0.0);
                std::fill(vy_.begin(), vy_.end(), 0.0);
                std::fill(vz_.begin(), vz_.end(), 0.0);
            }
            // semi-implicit Euler (the MD integrator FIRE is usually run with)
            double max_move2 = 0;
            for (std::size_t i = 0; i < n; ++i) {
                vx_[i] += dt * fx_[i];
                vy_[i] += dt * fy_[i];
                vz_[i] += dt * fz_[i];
                double dx = dt * vx_[i], dy = dt * vy_[i], dz = dt * vz_[i];
                // limit a step to a tenth of the smallest radius (the first steps from random
                // overlap strongly)
                const double m2 = dx * dx + dy * dy + dz * dz, cap = 0.1;
                if (m2 > cap * cap) {
                    const double s = cap / std::sqrt(m2);
                    dx *= s;
                    dy *= s;
                    dz *= s;
                }
                x_[i] = wrap(x_[i] + dx);
                y_[i] = wrap(y_[i] + dy);
                z_[i] = wrap(z_[i] + dz);
                const double ex = image(x_[i] - xr_[i]), ey = image(y_[i] - yr_[i]),
                             ez = image(z_[i] - zr_[i]);
                max_move2 = std::max(max_move2, ex * ex + ey * ey + ez * ez);
            }
            if (max_move2 > 0.25 * skin_ * skin_) list_valid_ = false;
            compute_forces();
        }
        return it;
    }

    Stats stats() {
        if (!list_valid_) build_list();
        Stats s;
        const std::size_t n = r_.size();
        std::vector<double> fx(n, 0), fy(n, 0), fz(n, 0);
        double fsum = 0;
        for (std::size_t k = 0; k < pi_.size(); ++k) {
            const int i = pi_[k], j = pj_[k];
            const double dx = image(x_[j] - x_[i]), dy = image(y_[j] - y_[i]),
                         dz = image(z_[j] - z_[i]);
            const double d2 = dx * dx + dy * dy + dz * dz, sum = r_[i] + r_[j];
            if (d2 >= sum * sum) continue;
            const double d = std::sqrt(d2), ov = sum - d;
            ++s.contacts;
            s.mean_overlap += ov;
            s.max_overlap = std::max(s.max_overlap, ov);
            fsum += ov;
            // lens volume of two overlapping spheres
            const double a = r_[i], b = r_[j];
            s.overlap_volume +=
                std::numbers::pi * ov * ov *
                (d * d + 2 * d * b - 3 * b * b + 2 * d * a + 6 * a * b - 3 * a * a) / (12 * d);
            const double f = ov / d;
            fx[j] += f * dx;
            fy[j] += f * dy;
            fz[j] += f * dz;
            fx[i] -= f * dx;
            fy[i] -= f * dy;
            fz[i] -= f * dz;
        }
        if (s.contacts) {
            s.mean_overlap /= s.contacts;
            s.mean_contact_force = fsum / s.contacts;
        }
        for (std::size_t i = 0; i < n; ++i) {
            const double u = std::sqrt(fx[i] * fx[i] + fy[i] * fy[i] + fz[i] * fz[i]);
            s.mean_unbalanced += u;
            s.max_unbalanced = std::max(s.max_unbalanced, u);
        }
        s.mean_unbalanced /= n;
        return s;
    }

  private:
    double wrap(double v) const { return v < 0 ? v + side_ : (v >= side_ ? v - side_ : v); }
    double image(double d) const {
        const double h = 0.5 * side_;
        return d > h ? d - side_ : (d < -h ? d + side_ : d);
    }

    void build_list() {
        const std::size_t n = r_.size();
        const double reach_max = 2 * rmax_ + skin_;
        const int m = std::max(3, static_cast<int>(side_ / reach_max));
        const double cell = side_ / m;
        std::vector<int> head(static_cast<std::size_t>(m) * m * m, -1), next(n, -1);
        auto c = [&](double v) { return std::min(m - 1, static_cast<int>(v / cell)); };
        for (int i = static_cast<int>(n) - 1; i >= 0; --i) {
            const std::size_t k =
                (static_cast<std::size_t>(c(z_[i])) * m + c(y_[i])) * m + c(x_[i]);
            next[i] = head[k];
            head[k] = i;
        }
        pi_.clear();
        pj_.clear();
        for (int i = 0; i < static_cast<int>(n); ++i) {
            const int cx = c(x_[i]), cy = c(y_[i]), cz = c(z_[i]);
            for (int dz = -1; dz <= 1; ++dz)
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int X = (cx + dx + m) % m, Y = (cy + dy + m) % m,
                                  Z = (cz + dz + m) % m;
                        for (int j = head[(static_cast<std::size_t>(Z) * m + Y) * m + X]; j >= 0;
                             j = next[j]) {
                            if (j <= i) continue;
                            const double ex = image(x_[j] - x_[i]), ey = image(y_[j] - y_[i]),
                                         ez = image(z_[j] - z_[i]);
                            const double reach = r_[i] + r_[j] + skin_;
                            if (ex * ex + ey * ey + ez * ez < reach * reach) {
                                pi_.push_back(i);
                                pj_.push_back(j);
                            }
                        }
                    }
        }
        xr_ = x_;
        yr_ = y_;
        zr_ = z_;
        list_valid_ = true;
    }

    void compute_forces() {
        if (!list_valid_) build_list();
        std::fill(fx_.begin(), fx_.end(), 0.0);
        std::fill(fy_.begin(), fy_.end(), 0.0);
        std::fill(fz_.begin(), fz_.end(), 0.0);
        for (std::size_t k = 0; k < pi_.size(); ++k) {
            const int i = pi_[k], j = pj_[k];
            const double dx = image(x_[j] - x_[i]), dy = image(y_[j] - y_[i]),
                         dz = image(z_[j] - z_[i]);
            const double d2 = dx * dx + dy * dy + dz * dz, sum = r_[i] + r_[j];
            if (d2 >= sum * sum) continue;
            const double d = std::sqrt(d2);
            const double f = (sum - d) / d;  // unit stiffness, frictionless
            fx_[j] += f * dx;
            fy_[j] += f * dy;
            fz_[j] += f * dz;
            fx_[i] -= f * dx;
            fy_[i] -= f * dy;
            fz_[i] -= f * dz;
        }
    }

    std::vector<double> r_, x_, y_, z_, vx_, vy_, vz_, fx_, fy_, fz_, xr_, yr_, zr_;
    std::vector<int> pi_, pj_;
    double side_, rmax_, skin_ = 0.15;
    bool list_valid_ = false;
};

void validate(const PackingParams& p) {
    if (!(p.side_m > 0) || p.ball_count <= 0 || !(p.radius_min_m > 0) ||
        !(p.radius_max_m >= p.radius_min_m))
        throw std::invalid_argument(
            "PackingParams: need side > 0, ball_count > 0, 0 < radius_min <= radius_max");
    const double mean_r3 = (std::pow(p.radius_max_m, 4) - std::pow(p.radius_min_m, 4)) /
                           (4 * std::max(p.radius_max_m - p.radius_min_m, 1e-300));
    const double r3 = p.radius_max_m > p.radius_min_m ? mean_r3 : std::pow(p.radius_min_m, 3);
    const double fraction =
        p.ball_count * 4.0 / 3.0 * std::numbers::pi * r3 / std::pow(p.side_m, 3);
    if (fraction > 0.74)
        throw std::invalid_argument("PackingParams: " + std::to_string(p.ball_count) +
                                    " balls cannot fit in the cube (nominal solid fraction " +
                                    std::to_string(fraction) + ")");
}

}  // namespace

Packing build_packing(const PackingParams& params,
                      const std::function<void(const std::string&)>& log) {
    validate(params);
    const auto t0 = std::chrono::steady_clock::now();
    auto say = [&](const std::string& s) {
        if (log) log(s);
    };
    const double unit = 0.5 * (params.radius_min_m + params.radius_max_m);  // mean radius
    std::mt19937_64 rng(params.seed);
    // Portable uniform [0,1) from the 53 high bits (std distributions are implementation-defined).
    auto uniform = [&] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
    const std::size_t n = static_cast<std::size_t>(params.ball_count);
    std::vector<double> r(n);
    for (double& v : r)
        v = (params.radius_min_m + (params.radius_max_m - params.radius_min_m) * uniform()) / unit;
    PeriodicPacking pack(r, params.side_m / unit);
    // Placement with reduced radii would only shorten the first relaxation cycles; the
    // FIRE relaxation from random centres at full radii reaches the same jammed state.
    for (std::size_t i = 0; i < n; ++i) {
        pack.x()[i] = uniform() * pack.side();
        pack.y()[i] = uniform() * pack.side();
        pack.z()[i] = uniform() * pack.side();
    }
    // Relax at the nominal cube; while the mean overlap is above the target, expand the
    // periodic cell a little (the balls keep their radii) and relax again.
    const double target = 0.0035, accept = 0.0045;  // overlap / mean radius; acceptance is 0.005
    // Coarse relaxation (unbalanced force ratio 1e-2) while the cell is adjusted, then
    // the fine one (1e-3, at most 25,000 cycles: near jamming FIRE converges slowly and
    // the build must stay within 120 s) at the final cell; a fine state still too dense
    // goes round again. The achieved ratio is reported.
    int iterations = pack.relax(1e-2, 30000);
    auto s = pack.stats();
    say("packing: relaxed in " + std::to_string(iterations) + " cycles, mean overlap " +
        std::to_string(s.mean_overlap));
    for (int fine = 0; fine < 2; ++fine) {
        for (int round = 0; round < 30 && s.mean_overlap > (fine ? accept : target * 1.1);
             ++round) {
            pack.scale_cell(1.0 + 0.5 * (s.mean_overlap - target));
            iterations += pack.relax(1e-2, 20000);
            s = pack.stats();
            say("packing: cell " + std::to_string(pack.side() * unit * 1e3) + " mm, mean overlap " +
                std::to_string(s.mean_overlap) + ", " + std::to_string(iterations) + " cycles");
        }
        iterations += pack.relax(1e-3, 25000);
        s = pack.stats();
        say("packing: fine relaxation, mean overlap " + std::to_string(s.mean_overlap) + ", " +
            std::to_string(iterations) + " cycles");
        if (s.mean_overlap <= accept) break;
    }
    Packing out;
    out.params = params;
    out.cell_side_m = pack.side() * unit;
    out.x.resize(n);
    out.y.resize(n);
    out.z.resize(n);
    out.radius.resize(n);
    double volume = 0;
    for (std::size_t i = 0; i < n; ++i) {
        out.x[i] = pack.x()[i] * unit;
        out.y[i] = pack.y()[i] * unit;
        out.z[i] = pack.z()[i] * unit;
        out.radius[i] = r[i] * unit;
        volume += 4.0 / 3.0 * std::numbers::pi * r[i] * r[i] * r[i];
    }
    out.solid_fraction = (volume - s.overlap_volume) / std::pow(pack.side(), 3);
    out.mean_overlap_ratio = s.mean_overlap;  // already in mean radii
    out.unbalanced_force_ratio =
        s.mean_contact_force > 0 ? s.mean_unbalanced / s.mean_contact_force : 0.0;
    out.coordination_number = 2.0 * static_cast<double>(s.contacts) / static_cast<double>(n);
    out.build_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    say("packing: " + std::to_string(n) + " balls, solid fraction " +
        std::to_string(out.solid_fraction) + ", coordination " +
        std::to_string(out.coordination_number) + ", " + std::to_string(out.build_seconds) + " s");
    return out;
}

namespace {
constexpr char kMagic[8] = {'R', 'F', 'T', 'P', 'A', 'C', 'K', '1'};
constexpr std::uint32_t kFormatVersion = 3;  // bump when the build algorithm changes

std::uint64_t params_hash(const PackingParams& p) {
    std::uint64_t h =
        1469598103934665603ull;  // FNV-1a over the parameter bytes and the format version
    auto mix = [&](const void* data, std::size_t len) {
        const auto* b = static_cast<const unsigned char*>(data);
        for (std::size_t i = 0; i < len; ++i) {
            h ^= b[i];
            h *= 1099511628211ull;
        }
    };
    mix(&kFormatVersion, sizeof kFormatVersion);
    mix(&p.side_m, sizeof p.side_m);
    mix(&p.ball_count, sizeof p.ball_count);
    mix(&p.radius_min_m, sizeof p.radius_min_m);
    mix(&p.radius_max_m, sizeof p.radius_max_m);
    mix(&p.seed, sizeof p.seed);
    return h;
}

template <class T>
void put(std::ostream& o, const T& v) {
    o.write(reinterpret_cast<const char*>(&v), sizeof v);
}
template <class T>
bool get(std::istream& i, T& v) {
    return static_cast<bool>(i.read(reinterpret_cast<char*>(&v), sizeof v));
}

bool read_cache(const std::filesystem::path& file, const PackingParams& p, Packing& out) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return false;
    char magic[8];
    std::uint32_t version = 0;
    if (!in.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0 || !get(in, version) ||
        version != kFormatVersion)
        return false;
    PackingParams q;
    if (!get(in, q.side_m) || !get(in, q.ball_count) || !get(in, q.radius_min_m) ||
        !get(in, q.radius_max_m) || !get(in, q.seed))
        return false;
    if (q.side_m != p.side_m || q.ball_count != p.ball_count || q.radius_min_m != p.radius_min_m ||
        q.radius_max_m != p.radius_max_m || q.seed != p.seed)
        return false;
    out.params = q;
    if (!get(in, out.cell_side_m) || !get(in, out.solid_fraction) ||
        !get(in, out.mean_overlap_ratio) || !get(in, out.unbalanced_force_ratio) ||
        !get(in, out.coordination_number) || !get(in, out.build_seconds))
        return false;
    const std::size_t n = static_cast<std::size_t>(p.ball_count);
    for (auto* v : {&out.x, &out.y, &out.z, &out.radius}) {
        v->resize(n);
        if (!in.read(reinterpret_cast<char*>(v->data()),
                     static_cast<std::streamsize>(n * sizeof(double))))
            return false;
    }
    char extra;
    if (in.read(&extra, 1)) return false;  // trailing bytes: not our file
    for (std::size_t i = 0; i < n; ++i)
        if (!(out.radius[i] > 0) || !std::isfinite(out.x[i] + out.y[i] + out.z[i])) return false;
    return true;
}
}  // namespace

Packing load_or_build_packing(const PackingParams& params, const std::filesystem::path& cache_dir,
                              const std::function<void(const std::string&)>& log) {
    validate(params);
    char name[64];
    std::snprintf(name, sizeof name, "packing-%016llx.bin",
                  static_cast<unsigned long long>(params_hash(params)));
    const auto file = cache_dir / name;
    Packing p;
    if (read_cache(file, params, p)) {
        if (log) log("packing: loaded " + file.string());
        return p;
    }
    p = build_packing(params, log);
    std::error_code ec;
    std::filesystem::create_directories(cache_dir, ec);
    // Write to a unique temporary name and rename, so a concurrent reader never sees half a file.
    const auto tmp =
        cache_dir / (std::string(name) + ".tmp" +
                     std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    {
        std::ofstream o(tmp, std::ios::binary);
        if (o) {
            o.write(kMagic, 8);
            put(o, kFormatVersion);
            put(o, params.side_m);
            put(o, params.ball_count);
            put(o, params.radius_min_m);
            put(o, params.radius_max_m);
            put(o, params.seed);
            put(o, p.cell_side_m);
            put(o, p.solid_fraction);
            put(o, p.mean_overlap_ratio);
            put(o, p.unbalanced_force_ratio);
            put(o, p.coordination_number);
            put(o, p.build_seconds);
            for (auto* v : {&p.x, &p.y, &p.z, &p.radius})
                o.write(reinterpret_cast<const char*>(v->data()),
                        static_cast<std::streamsize>(v->size() * sizeof(double)));
        }
        if (!o) {
            if (log) log("packing: could not write cache " + tmp.string());
            std::filesystem::remove(tmp, ec);
            return p;
        }
    }
    std::filesystem::rename(tmp, file, ec);
    if (ec) std::filesystem::remove(tmp, ec);
    if (log) log("packing: cached " + file.string());
    return p;
}

}  // namespace rftdem::dem
