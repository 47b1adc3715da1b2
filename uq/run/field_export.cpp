#include "uq/run/field_export.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <stdexcept>

#include "dem/packing.hpp"
#include "dem/specimen.hpp"
#include "dem/vtk.hpp"
#include "field/lognormal.hpp"
#include "field/sampler.hpp"
#include "uq/store/hdf5_writer.hpp"
#include "uq/study/paths.hpp"
#include "uq/run/scene.hpp"
#include "uq/study/study.hpp"

namespace rftdem::uq {
namespace {

// Version of the layout documented in field_export.hpp: 1 before the file described itself
// (no units, the sampler as one string), 2 since.
constexpr int kFieldSchemaVersion = 2;

// Refuses to write over anything but a field file of rftdem's own: a study file, a results
// file or any other file is kept.
void check_field_output(const std::filesystem::path& out_path) {
    check_output_path(out_path, "field file");
    std::error_code ec;
    if (!std::filesystem::exists(out_path, ec)) return;
    const std::string kind = root_string_attribute(out_path, "kind").value_or("");
    if (kind != "rftdem field draws")
        throw InputError(
            fmt::format("{}: exists and is not a field file of rftdem field; "
                        "give another output path (-o)",
                        out_path.string()));
}

std::vector<FieldSizeRow> write_field_file(const Study& study, const FieldRunOptions& options,
                                           const std::filesystem::path& out_path);
}  // namespace

std::vector<FieldSizeRow> run_field_study(const Study& study, const FieldRunOptions& options) {
    std::filesystem::path out_path = options.output;
    if (out_path.empty())
        out_path = study.source.parent_path() / (study.source.stem().string() + "-field.h5");
    check_field_output(out_path);
    const std::filesystem::path tmp = out_path.string() + ".tmp";
    try {
        return write_field_file(study, options, out_path);
    } catch (const Hdf5WriteError& e) {
        // a full or read-only disk: the earlier file, if any, is untouched
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
        throw std::runtime_error(fmt::format("{}: cannot be written ({}); {} is unchanged",
                                             tmp.string(), e.what(), out_path.string()));
    } catch (const std::filesystem::filesystem_error& e) {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
        throw std::runtime_error(fmt::format("{}: cannot be written ({}); {} is unchanged",
                                             tmp.string(), e.code().message(), out_path.string()));
    }
}

namespace {
std::vector<FieldSizeRow> write_field_file(const Study& study, const FieldRunOptions& options,
                                           const std::filesystem::path& out_path) {
    using Clock = std::chrono::steady_clock;
    Console quiet(Console::Level::quiet);
    Console& console = options.console ? *options.console : quiet;
    const auto log = [&](const std::string& line) { console.detail(line); };
    const dem::Packing packing =
        dem::load_or_build_packing(packing_params(study), cache_dir(study), log);
    console.info(fmt::format("mother cube: {} balls (solid fraction {:.3f})", packing.x.size(),
                             packing.solid_fraction));
    std::vector<dem::Specimen> specimens;
    for (double d : study.specimen.diameters_mm)
        specimens.push_back(dem::carve(packing, d * 1e-3, study.specimen.bond_gap_ratio));
    const field::PointSet cube = cube_points(packing);
    const std::size_t n = cube.size();

    const std::filesystem::path tmp = out_path.string() + ".tmp";

    std::vector<FieldSizeRow> rows;
    Hdf5Writer file(tmp);
    file.attribute("/", "schema_version", std::int64_t{kFieldSchemaVersion});
    file.attribute("/", "kind", std::string("rftdem field draws"));
    file.attribute("/", "rftdem_version", options.version);
    file.attribute("/", "study_text", to_toml(study));
    file.attribute("/", "draws", std::int64_t{options.draws});
    file.group("/cube");
    file.attribute("/cube", "description",
                   std::string("the mother cube's balls, the points the fields are drawn on"));
    file.dataset("/cube", "x_m", packing.x, "m", "ball centre x");
    file.dataset("/cube", "y_m", packing.y, "m", "ball centre y");
    file.dataset("/cube", "z_m", packing.z, "m", "ball centre z (the loading axis)");
    file.dataset("/cube", "radius_m", packing.radius, "m", "ball radius");
    file.group("/particles");
    for (std::size_t k = 0; k < specimens.size(); ++k) {
        const std::string g = fmt::format("/particles/d{}", k);
        file.group(g);
        file.attribute(g, "diameter_mm", study.specimen.diameters_mm[k]);
        file.dataset(g, "mother_index", specimens[k].mother_index, "1",
                     "index into /cube of each of the particle's balls");
    }
    file.group("/grid_points");

    std::map<std::string, std::unique_ptr<field::GaussianSampler>> samplers;
    for (const auto& p : sweep_points(study)) {
        const Study& s = p.study;
        if (!has_field(s)) {
            console.info(fmt::format("{}: COV = 0, no field (homogeneous)", p.label()));
            continue;
        }
        std::unique_ptr<field::GaussianSampler> sampler;
        try {
            sampler = field::make_sampler(cube, kernel_spec(s), sampler_settings(s));
        } catch (const std::invalid_argument& e) {
            throw StudyError(fmt::format("{}: [field] of sweep point '{}': {}",
                                         study.source.string(), p.label(), e.what()));
        }
        const auto& rep = sampler->report();
        console.info(fmt::format("{}: {}", p.label(), rep.summary()));
        std::vector<double> normal(n), coefficient(static_cast<std::size_t>(options.draws) * n);
        const auto t0 = Clock::now();
        for (int r = 0; r < options.draws; ++r) {
            sampler->draw(s.study.seed, static_cast<std::uint64_t>(r), 0, normal);
            field::to_coefficient(
                s.field.cov, normal,
                std::span<double>(coefficient).subspan(static_cast<std::size_t>(r) * n, n));
        }
        const double per_draw =
            std::chrono::duration<double>(Clock::now() - t0).count() / options.draws;
        const std::string g = fmt::format("/grid_points/p{}", p.index);
        file.group(g);
        file.attribute(g, "label", p.label());
        file.attribute(g, "sampler", rep.summary());
        file.attribute(g, "method", rep.method);
        file.attribute(g, "kernel", s.field.kernel);
        file.attribute(g, "cov", s.field.cov);
        file.attribute(g, "sof_x_m", s.field.sof_m[0]);
        file.attribute(g, "sof_y_m", s.field.sof_m[1]);
        file.attribute(g, "sof_z_m", s.field.sof_m[2]);
        file.attribute(g, "modes", std::int64_t{rep.modes});
        file.attribute(g, "neighbours", std::int64_t{rep.neighbours});
        file.attribute(g, "jitter", rep.jitter);
        file.attribute(g, "captured_variance", rep.captured_variance);
        file.attribute(g, "mean_variance_error", rep.mean_variance_error);
        file.attribute(g, "max_pointwise_variance_error", rep.max_pointwise_variance_error);
        file.attribute(g, "max_correlation_error", rep.max_correlation_error);
        file.attribute(g, "setup_seconds", rep.setup_seconds);
        file.attribute(g, "draw_seconds", per_draw);
        file.attribute(g, "memory_bytes", static_cast<std::int64_t>(rep.memory_bytes));
        file.dataset(g, "coefficient", coefficient, "1",
                     "lognormal field coefficient (mean 1, COV field.cov) at each /cube ball, one "
                     "row per draw",
                     static_cast<std::size_t>(options.draws));

        for (std::size_t k = 0; k < specimens.size(); ++k) {
            const auto& sp = specimens[k];
            std::vector<double> values;
            values.reserve(sp.ball_count() * static_cast<std::size_t>(options.draws));
            for (int r = 0; r < options.draws; ++r)
                for (int m : sp.mother_index)
                    values.push_back(
                        coefficient[static_cast<std::size_t>(r) * n + static_cast<std::size_t>(m)]);
            const auto st = field::field_statistics(values);
            FieldSizeRow row;
            row.grid_label = p.label();
            row.diameter_mm = study.specimen.diameters_mm[k];
            row.balls = sp.ball_count();
            row.method = rep.method;
            row.modes = rep.modes;
            row.neighbours = rep.neighbours;
            row.jitter = rep.jitter;
            row.mean_variance_error = rep.mean_variance_error;
            row.max_pointwise_variance_error = rep.max_pointwise_variance_error;
            row.setup_seconds = rep.setup_seconds;
            row.seconds_per_draw = per_draw;
            row.mean = st.mean;
            row.cov = st.cov;
            row.min = st.min;
            row.max = st.max;
            row.weak_fraction = st.weak_fraction;
            row.weak_count_per_draw = static_cast<double>(st.weak_count) / options.draws;
            rows.push_back(row);
        }
        if (options.vtk) {
            const auto vtk = out_path.parent_path() /
                             fmt::format("{}-p{}.vtp", out_path.stem().string(), p.index);
            std::vector<dem::Vec3> centres(n);
            for (std::size_t i = 0; i < n; ++i)
                centres[i] = {packing.x[i], packing.y[i], packing.z[i]};
            const std::vector<double> first(coefficient.begin(),
                                            coefficient.begin() + static_cast<long>(n));
            dem::write_vtp_points(vtk, centres,
                                  {{"coefficient", 1, &first}, {"radius_m", 1, &packing.radius}});
            console.detail(fmt::format("wrote {}", vtk.string()));
        }
    }
    file.close();
    std::filesystem::rename(tmp, out_path);
    console.info(fmt::format("fields written to {}", out_path.string()));
    return rows;
}
}  // namespace

std::string field_table(const std::vector<FieldSizeRow>& rows) {
    std::size_t w = 11;
    for (const auto& r : rows) w = std::max(w, r.grid_label.size());
    std::string out = fmt::format(
        "{:<{}} {:>6} {:>6} {:>10} {:>9} {:>9} {:>9} {:>8} {:>8} {:>6} {:>6} {:>6} {:>6} {:>6} "
        "{:>8}\n",
        "grid point", w, "d mm", "n", "method", "modes|jit", "var err", "worst", "setup s",
        "draw s", "mean", "COV", "min", "max", "weak", "weak n");
    for (const auto& r : rows) {
        out += fmt::format(
            "{:<{}} {:>6.3g} {:>6} {:>10} {:>9} {:>9.2e} {:>9.2e} {:>8.3f} {:>8.4f} {:>6.3f} "
            "{:>6.3f} {:>6.3f} {:>6.3f} {:>6.3f} {:>8.1f}\n",
            r.grid_label, w, r.diameter_mm, r.balls, r.method,
            r.modes > 0 ? fmt::format("{}", r.modes)
                        : (r.neighbours > 0 ? fmt::format("nb={}", r.neighbours)
                                            : fmt::format("{:.0e}", r.jitter)),
            r.mean_variance_error, r.max_pointwise_variance_error, r.setup_seconds,
            r.seconds_per_draw, r.mean, r.cov, r.min, r.max, r.weak_fraction,
            r.weak_count_per_draw);
    }
    return out;
}

}  // namespace rftdem::uq
