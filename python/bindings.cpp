// _rftdem: the compiled half of the `rftdem` Python package. It exposes the functions the
// command line calls (uq::load_study, parse_study, to_toml, run_study, ResultsStore::read,
// report_json, the field sampler), converting their records into NumPy arrays; the pure-Python
// half (python/rftdem/) gives them their Python shape. Nothing here computes what the command
// cannot: a run from Python is the same run_study, so its records are the command's, bit for bit.
//
// HDF5, Anasazi and MPI stay behind the uq/ and field/ interfaces: none of their headers is
// included here.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstdint>
#include <exception>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "field/lognormal.hpp"
#include "field/points.hpp"
#include "field/sampler.hpp"
#include "rftdem_version.hpp"
#include "calibration/section.hpp"
#include "uq/run/console.hpp"
#include "uq/store/record.hpp"
#include "uq/report/report_format.hpp"
#include "uq/store/results_store.hpp"
#include "uq/run/runner.hpp"
#include "uq/stats/size_effect.hpp"
#include "uq/stats/weibull.hpp"
#include "uq/run/scene.hpp"
#include "uq/study/study.hpp"

namespace py = pybind11;
using namespace rftdem;

namespace {

// The version string the command stores in the results files it writes.
std::string version_text() {
    return std::string("rftdem ") + RFTDEM_VERSION + " (git " + RFTDEM_GIT_REVISION + ")";
}

template <class T>
py::array_t<T> to_array(const std::vector<T>& v) {
    py::array_t<T> out(static_cast<py::ssize_t>(v.size()));
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
}

// One NumPy array per scalar column of `records` (the columns of uq/store/record.hpp, under the
// names the results file uses), and their units and descriptions.
template <class Record>
py::dict columns_of(const std::vector<Record>& records, const uq::FieldColumns<Record>& columns,
                    py::dict& units, py::dict& descriptions, const std::string& prefix = "") {
    py::dict out;
    columns.for_each([&](const auto& column) {
        using T = std::decay_t<decltype(column.get(records.front()))>;
        std::vector<T> values;
        values.reserve(records.size());
        for (const auto& r : records) values.push_back(column.get(r));
        const std::string name = prefix + column.name;
        if constexpr (std::is_same_v<T, bool>) {
            py::array_t<bool> a(static_cast<py::ssize_t>(values.size()));
            for (std::size_t k = 0; k < values.size(); ++k) a.mutable_data()[k] = values[k];
            out[name.c_str()] = a;
        } else {
            out[name.c_str()] = to_array(values);
        }
        units[name.c_str()] = column.unit;
        descriptions[name.c_str()] = column.description;
    });
    return out;
}

// One realization as a dict: its scalar columns, its curve and its bond breaks.
py::dict record_dict(const uq::RealizationRecord& r) {
    py::dict units, descriptions, break_units, break_descriptions;
    const std::vector<uq::RealizationRecord> one{r};
    py::dict scalars = columns_of(one, uq::realization_columns(), units, descriptions);
    py::dict out;
    for (auto item : scalars) out[item.first] = item.second.attr("item")(0);  // a Python scalar
    out["curve_displacement_m"] = to_array(r.curve_displacement_m);
    out["curve_force_n"] = to_array(r.curve_force_n);
    out["breaks"] = columns_of(r.breaks, uq::break_columns(), break_units, break_descriptions);
    units["curve_displacement_m"] = "m";
    units["curve_force_n"] = "N";
    out["units"] = units;
    out["break_units"] = break_units;
    return out;
}

py::list cells_of(const uq::Study& study) {
    py::list out;
    for (const auto& c : uq::study_cells(study)) {
        py::dict d;
        d["index"] = c.index;
        d["grid_point"] = c.grid_point;
        d["size_index"] = c.size_index;
        d["diameter_m"] = c.diameter_m;
        d["label"] = c.label;
        out.append(d);
    }
    return out;
}

py::list sweep_points_of(const uq::Study& study) {
    py::list out;
    for (const auto& p : uq::sweep_points(study)) {
        py::dict d;
        d["index"] = p.index;
        d["label"] = p.label();
        py::dict a;
        for (const auto& [key, value] : p.assignments) a[key.c_str()] = value;
        d["assignments"] = a;
        out.append(d);
    }
    return out;
}

uq::Console::Level level_of(int verbosity) {
    return verbosity <= 0   ? uq::Console::Level::quiet
           : verbosity == 1 ? uq::Console::Level::normal
                            : uq::Console::Level::verbose;
}

// run_study with the Python caller in charge of stopping it. The run itself holds no GIL; the
// progress hook takes it on the calling thread (run_study calls its hook there), checks for a
// pending signal (Ctrl-C: Python's handler only runs when the interpreter gets the chance) and
// calls the user's callback on each stored realization. A KeyboardInterrupt, or any exception
// from the callback, stops the run; it is re-raised once the finished realizations are stored.
py::dict run_study(const uq::Study& study, std::int64_t threads, const std::string& output,
                   const py::object& callback, int verbosity) {
    uq::Console console(level_of(verbosity));
    uq::RunOptions options;
    options.threads = threads;
    if (!output.empty()) options.output = output;
    options.version = version_text();
    options.console = &console;
    std::optional<py::error_already_set> pending;
    options.progress = [&](const uq::RunProgress& p) -> bool {
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {
            pending.emplace();
            return false;
        }
        if (callback.is_none() || p.record == nullptr) return true;
        try {
            py::object answer = callback(p.stored, p.total, record_dict(*p.record));
            // False (not None) from the callback stops the run.
            if (py::isinstance<py::bool_>(answer) && !answer.cast<bool>()) return false;
        } catch (py::error_already_set& e) {
            pending.emplace(std::move(e));
            return false;
        }
        return true;
    };
    uq::StudyOutcome outcome;
    std::exception_ptr failure;
    {
        py::gil_scoped_release nogil;
        try {
            outcome = uq::run_study(study, options);
        } catch (...) {
            failure = std::current_exception();
        }
    }
    options.progress = nullptr;  // it refers to `pending`, which is about to be raised
    if (pending) {
        if (pending->matches(PyExc_KeyboardInterrupt) && failure) {
            // The interrupt, with what was kept.
            try {
                std::rethrow_exception(failure);
            } catch (const uq::RunStopped& e) {
                PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
                throw py::error_already_set();
            } catch (...) {
            }
        }
        throw std::move(*pending);
    }
    if (failure) std::rethrow_exception(failure);
    py::dict out;
    out["results_path"] = outcome.results_path.string();
    out["realizations_run"] = outcome.realizations_run;
    out["realizations_resumed"] = outcome.realizations_resumed;
    out["wall_seconds"] = outcome.wall_seconds;
    py::dict metrics;
    for (const auto& m : outcome.metrics) metrics[m.name.c_str()] = m.value;
    out["metrics"] = metrics;
    return out;
}

py::dict crush_one(const uq::Study& study, int cell, int realization, int verbosity) {
    uq::Console console(level_of(verbosity));
    uq::RunOptions options;
    options.console = &console;
    uq::RealizationRecord record;
    {
        py::gil_scoped_release nogil;
        record = uq::crush_one(study, cell, realization, options);
    }
    return record_dict(record);
}

// The study's field (its kernel, SOF, method and error targets, and its COV for the lognormal
// coefficient) drawn on the caller's points: realizations r from the stream (study.seed, r,
// stream), as a run draws on the mother cube.
py::dict draw_field(const uq::Study& study,
                    const py::array_t<double, py::array::c_style | py::array::forcecast>& points,
                    const std::vector<std::uint64_t>& realizations, std::uint64_t stream) {
    if (points.ndim() != 2 || points.shape(1) != 3)
        throw py::value_error("points must be an array of shape (n, 3), in metres");
    field::PointSet set;
    const auto n = static_cast<std::size_t>(points.shape(0));
    const double* p = points.data();
    for (std::size_t i = 0; i < n; ++i) set.push_back(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    const auto kernel = uq::kernel_spec(study);
    const auto settings = uq::sampler_settings(study);
    py::array_t<double> normal(
        {static_cast<py::ssize_t>(realizations.size()), static_cast<py::ssize_t>(n)});
    py::array_t<double> coefficient(
        {static_cast<py::ssize_t>(realizations.size()), static_cast<py::ssize_t>(n)});
    double* z = normal.mutable_data();
    double* c = coefficient.mutable_data();
    field::SamplerReport report;
    {
        py::gil_scoped_release nogil;
        std::unique_ptr<field::GaussianSampler> sampler;
        try {
            sampler = field::make_sampler(set, kernel, settings);
        } catch (const std::invalid_argument& e) {
            throw uq::StudyError(study.source.string() + ": [field]: " + e.what());
        }
        for (std::size_t k = 0; k < realizations.size(); ++k) {
            std::span<double> zk(z + k * n, n), ck(c + k * n, n);
            sampler->draw(study.study.seed, realizations[k], stream, zk);
            field::to_coefficient(study.field.cov, zk, ck);
        }
        report = sampler->report();
    }
    py::dict r;
    r["method"] = report.method;
    r["reason"] = report.reason;
    r["met_targets"] = report.met_targets;
    r["n"] = report.n;
    r["modes"] = report.modes;
    r["neighbours"] = report.neighbours;
    r["jitter"] = report.jitter;
    r["captured_variance"] = report.captured_variance;
    r["mean_variance_error"] = report.mean_variance_error;
    r["max_pointwise_variance_error"] = report.max_pointwise_variance_error;
    r["max_correlation_error"] = report.max_correlation_error;
    r["setup_seconds"] = report.setup_seconds;
    r["draw_seconds"] = report.draw_seconds;
    r["memory_bytes"] = report.memory_bytes;
    r["summary"] = report.summary();
    py::dict out;
    out["normal"] = normal;
    out["coefficient"] = coefficient;
    out["report"] = r;
    return out;
}

// A results file as `rftdem report` reads it, in arrays: the realization columns, the curves and
// breaks (concatenated, with offsets), each row's sweep coordinates, the field draws, and the
// summaries as the command's JSON report (computed from the records, as the command does, when
// the file holds none).
py::dict read_results(const std::string& path) {
    uq::ResultsFile file;
    uq::Study study;
    {
        py::gil_scoped_release nogil;
        file = uq::ResultsStore::read(path);
    }
    try {
        study = uq::parse_study(file.study_text, path);
    } catch (const uq::StudyError& e) {
        throw uq::InputError(path + ": the stored study text does not parse with this rftdem (" +
                             file.rftdem_version + "): " + e.what());
    }
    const auto summaries = file.summaries.empty()
                               ? uq::summarize(study, file.records, {}, file.field_draws)
                               : file.summaries;
    py::dict out, units, descriptions;
    out["study_text"] = file.study_text;
    out["rftdem_version"] = file.rftdem_version;
    out["rftdem_versions"] = file.rftdem_versions;
    out["columns"] = columns_of(file.records, uq::realization_columns(), units, descriptions);

    std::vector<std::uint64_t> curve_offsets{0}, break_offsets{0};
    std::vector<double> curve_d, curve_f;
    std::vector<uq::BreakRecord> breaks;
    for (const auto& r : file.records) {
        curve_d.insert(curve_d.end(), r.curve_displacement_m.begin(), r.curve_displacement_m.end());
        curve_f.insert(curve_f.end(), r.curve_force_n.begin(), r.curve_force_n.end());
        curve_offsets.push_back(curve_d.size());
        breaks.insert(breaks.end(), r.breaks.begin(), r.breaks.end());
        break_offsets.push_back(breaks.size());
    }
    out["curve_offsets"] = to_array(curve_offsets);
    out["curve_displacement_m"] = to_array(curve_d);
    out["curve_force_n"] = to_array(curve_f);
    units["curve_displacement_m"] = "m";
    units["curve_force_n"] = "N";
    out["break_offsets"] = to_array(break_offsets);
    py::dict break_units, break_descriptions;
    out["breaks"] = columns_of(breaks, uq::break_columns(), break_units, break_descriptions);
    out["break_units"] = break_units;

    // Each row's coordinates: its diameter and its sweep point's value of every sweep key.
    const auto cells = uq::study_cells(study);
    const auto points = uq::sweep_points(study);
    std::vector<double> diameter_mm;
    py::dict coordinates;
    std::vector<std::string> keys;
    for (const auto& s : study.sweeps) keys.push_back(s.key);
    std::vector<std::vector<double>> values(keys.size());
    for (const auto& r : file.records) {
        const auto& cell = cells.at(static_cast<std::size_t>(r.sweep_point));
        diameter_mm.push_back(cell.diameter_m * 1e3);
        const auto& a = points.at(static_cast<std::size_t>(cell.grid_point)).assignments;
        for (std::size_t k = 0; k < keys.size(); ++k)
            values[k].push_back(k < a.size() ? a[k].second : std::nan(""));
    }
    coordinates["diameter_mm"] = to_array(diameter_mm);
    for (std::size_t k = 0; k < keys.size(); ++k)
        coordinates[keys[k].c_str()] = to_array(values[k]);
    out["coordinates"] = coordinates;

    py::dict draw_units, draw_descriptions;
    out["field_draws"] =
        columns_of(file.field_draws, uq::field_draw_columns(), draw_units, draw_descriptions);
    out["units"] = units;
    out["descriptions"] = descriptions;
    const uq::ReportInput in{path,       study.study.name, file.rftdem_version,
                             &summaries, &file.records,    &file.study_metrics};
    out["report_json"] = uq::report_json(in);
    out["summary_table"] = uq::summary_table(summaries);
    out["error_table"] = uq::error_table(summaries);
    return out;
}

}  // namespace

PYBIND11_MODULE(_rftdem, m) {
    m.doc() = "rftdem's compiled core; use the `rftdem` package, not this module";
    m.attr("version") = version_text();
    rftdem::calibration::declare_section();  // study files may hold [calibration]

    // Bad input is a ValueError, as a bad file is; the most derived is registered last, so that
    // it is the one a StudyError finds.
    static py::exception<uq::InputError> input_error(m, "InputError", PyExc_ValueError);
    static py::exception<uq::StudyError> study_error(m, "StudyError", input_error.ptr());
    static py::exception<uq::RunStopped> run_stopped(m, "RunStopped", PyExc_RuntimeError);
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const uq::StudyError& e) {
            study_error(e.what());
        } catch (const uq::InputError& e) {
            input_error(e.what());
        } catch (const uq::RunStopped& e) {
            run_stopped(e.what());
        }
    });

    py::class_<uq::Study>(m, "Study")
        .def("to_toml", [](const uq::Study& s) { return uq::to_toml(s); })
        .def_property_readonly("source", [](const uq::Study& s) { return s.source.string(); })
        .def_property_readonly("bases",
                               [](const uq::Study& s) {
                                   std::vector<std::string> out;
                                   for (const auto& b : s.bases) out.push_back(b.string());
                                   return out;
                               })
        .def("output_path", [](const uq::Study& s) { return s.output_path().string(); })
        .def("cells", &cells_of)
        .def("sweep_points", &sweep_points_of)
        .def("get_numeric", &uq::get_numeric);

    m.def("load_study", &uq::load_study, py::arg("path"),
          py::arg("overrides") = std::vector<std::string>{});
    m.def("parse_study", &uq::parse_study, py::arg("text"), py::arg("path"),
          py::arg("overrides") = std::vector<std::string>{});
    m.def("schema_keys", &uq::schema_keys);
    m.def("schema_markdown", &uq::schema_markdown);
    m.def("run_study", &run_study, py::arg("study"), py::arg("threads") = -1,
          py::arg("output") = "", py::arg("progress") = py::none(), py::arg("verbosity") = 0);
    m.def("crush_one", &crush_one, py::arg("study"), py::arg("cell"), py::arg("realization"),
          py::arg("verbosity") = 0);
    m.def("draw_field", &draw_field, py::arg("study"), py::arg("points"), py::arg("realizations"),
          py::arg("stream") = 0);
    m.def("read_results", &read_results, py::arg("path"));

    // The statistics of the C++ side (uq/stats/weibull.hpp, uq/stats/size_effect.hpp), the same
    // functions the runner's tables use; invalid data raises ValueError with their message.
    const auto fit_dict = [](const uq::WeibullFit& f) {
        py::dict d;
        d["m"] = f.weibull_modulus;
        d["sigma_c"] = f.characteristic_strength;
        d["r_squared"] = f.r_squared;
        d["n"] = f.sample_size;
        return d;
    };
    const auto interval = [](const uq::ConfidenceInterval& c) {
        return py::make_tuple(c.lower, c.upper);
    };
    m.def(
        "weibull_lsq",
        [fit_dict](const std::vector<double>& s) {
            return fit_dict(uq::fit_weibull_least_squares(s));
        },
        py::arg("strengths"));
    m.def(
        "weibull_ml",
        [fit_dict](const std::vector<double>& s) {
            return fit_dict(uq::fit_weibull_maximum_likelihood(s));
        },
        py::arg("strengths"));
    m.def(
        "weibull_bootstrap",
        [interval](const std::vector<double>& s, int resamples, double confidence,
                   std::uint64_t seed) {
            const uq::WeibullIntervals w = uq::bootstrap_weibull(s, resamples, confidence, seed);
            py::dict d;
            d["confidence"] = w.confidence;
            d["resamples_used"] = w.resamples_used;
            d["lsq_m"] = interval(w.lsq_weibull_modulus);
            d["lsq_sigma_c"] = interval(w.lsq_characteristic_strength);
            d["ml_m"] = interval(w.mle_weibull_modulus);
            d["ml_sigma_c"] = interval(w.mle_characteristic_strength);
            return d;
        },
        py::arg("strengths"), py::arg("resamples") = 1000, py::arg("confidence") = 0.95,
        py::arg("seed") = 1);
    m.def("lsq_modulus_bias", &uq::lsq_modulus_bias, py::arg("n"), py::arg("replicates") = 4000);
    m.def(
        "size_effect",
        [interval](const std::vector<double>& d, const std::vector<double>& sigma_c,
                   double confidence) {
            const uq::SizeEffectFit f = uq::fit_size_effect(d, sigma_c, confidence);
            py::dict out;
            out["slope"] = f.slope;
            out["intercept"] = f.intercept;
            out["slope_standard_error"] = f.slope_standard_error;
            out["slope_interval"] = interval(f.slope_interval);
            out["r_squared"] = f.r_squared;
            out["degrees_of_freedom"] = f.degrees_of_freedom;
            return out;
        },
        py::arg("diameters"), py::arg("sigma_c"), py::arg("confidence") = 0.95);
    m.def("student_t_quantile", &uq::student_t_quantile, py::arg("p"),
          py::arg("degrees_of_freedom"));
}
