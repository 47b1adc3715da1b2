// One pass of a study (pass.hpp): open the store, list what is missing, build the shared
// state, share the work among ranks and threads, crush and store, summarise.
#include "uq/run/pass.hpp"
#include "uq/store/metrics.hpp"
#include "uq/run/codec.hpp"
#include "uq/run/realization.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <type_traits>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "dem/crush.hpp"
#include "dem/packing.hpp"
#include "dem/specimen.hpp"
#include "field/sampler.hpp"
#include "uq/stats/control_variate.hpp"
#include "uq/store/results_store.hpp"
#include "uq/run/scene.hpp"
#include "uq/stats/size_effect.hpp"
#include "uq/stats/weibull.hpp"

namespace rftdem::uq::run_detail {
namespace {

struct Unit {
    int cell = 0;
    int realization = 0;
};

// Whether a results file's stored study text describes runs of `study` (text `text`): an
// earlier rftdem's text without keys added since (at their defaults) is the same study, and
// so is the same study with fewer realizations, other sequential targets or another estimator
// (realization k is the same crush whatever their number: its stream is (seed, k)), which this
// run then extends.
// A fixed-N study that would keep fewer realizations than the file holds is not the same.
bool same_runs(const std::string& stored, const Study& study, const std::string& text) {
    try {
        Study old = parse_study(stored, study.source);
        auto most = [](const MonteCarloSection& m) {
            return std::max(m.realizations, m.max_realizations);
        };
        if (study.monte_carlo.max_realizations == 0 &&
            most(old.monte_carlo) > study.monte_carlo.realizations)
            return false;
        auto& o = old.monte_carlo;
        const auto& n = study.monte_carlo;
        o.realizations = n.realizations;
        o.max_realizations = n.max_realizations;
        o.target_strength_half_width = n.target_strength_half_width;
        o.target_modulus_half_width = n.target_modulus_half_width;
        // The estimator reads the same crushes (and adds field draws, which cost no crush).
        o.estimator = n.estimator;
        o.field_draws = n.field_draws;
        o.controls = n.controls;
        o.control_min_r2 = n.control_min_r2;
        // The low fidelity is another file's crushes.
        o.low_fidelity = n.low_fidelity;
        o.low_fidelity_ratio = n.low_fidelity_ratio;
        // Crushes copied from other files are the crushes this study would run.
        old.study.reuse = study.study.reuse;
        return to_toml(old) == text;
    } catch (const std::exception&) {
        return false;  // unparsable: the store's own refusal says why
    }
}

// One pass of a study: runs what is missing of each cell below its cap (caps by cell; empty:
// the study's own number), stores it, and summarises the capped records. The steps are the
// member functions, in the order run_pass() calls them.
class Pass {
  public:
    Pass(const Study& study, const RunOptions& options, const std::vector<int>& caps)
        : study_(study),
          options_(options),
          caps_(caps),
          console_(options.console ? *options.console : quiet_),
          net_(options.transport ? *options.transport : serial_),
          root_(net_.rank() == 0),
          study_text_(to_toml(study)),
          cells_(study_cells(study)),
          points_(sweep_points(study)) {
        outcome_.results_path = options.output.empty() ? study.output_path() : options.output;
    }

    // 1. Open the results store (rank 0) and learn what is already in it; every rank learns
    //    the finished (cell, realization) pairs and whether field draws are to be made.
    void open_store() {
        std::vector<char> done_bytes, draw_flag;
        if (root_) {
            store_.emplace(ResultsStore::open(
                outcome_.results_path, study_text_, options_.version,
                [&](const std::string& stored) { return same_runs(stored, study_, study_text_); }));
            prior_summaries_ = store_->summaries();
            prior_metrics_ = store_->study_metrics();
            for (const auto& r : store_->records()) done_.insert({r.sweep_point, r.realization});
            reuse_crushes();
            for (const auto& [c, r] : done_) {
                put(done_bytes, c);
                put(done_bytes, r);
            }
            done_.clear();
            for (const auto& d : store_->field_draws())
                drawn_.insert({d.sweep_point, d.realization});
            draws_to_do_ = missing_draws(cells_, points_, drawn_);
            put<int>(draw_flag, draws_to_do_.empty() ? 0 : 1);
        }
        net_.broadcast(draw_flag);
        std::size_t flag_pos = 0;
        need_draws_ = take<int>(draw_flag, flag_pos) == 1;
        net_.broadcast(done_bytes);
        for (std::size_t pos = 0; pos < done_bytes.size();) {
            const int c = take<int>(done_bytes, pos);
            const int r = take<int>(done_bytes, pos);
            done_.insert({c, r});
        }
        outcome_.realizations_resumed = static_cast<int>(done_.size()) - reused_;
        outcome_.realizations_reused = reused_;
    }

    // 2. What is left to run, realization-major: a run stopped early has every cell about
    //    equally advanced. Within a realization the largest particles come first (a crush's
    //    cost grows about as d^4), so the pass ends on its shortest crushes and the threads
    //    that finish first wait for seconds, not for a large particle's minutes. The order
    //    changes no result: each crush depends on its cell and realization alone.
    void list_pending() {
        int max_r = 0;
        for (const auto& c : cells_) max_r = std::max(max_r, cap_of(c));
        std::vector<const Cell*> by_size;
        for (const auto& c : cells_) by_size.push_back(&c);
        std::stable_sort(by_size.begin(), by_size.end(), [](const Cell* x, const Cell* y) {
            return x->diameter_m > y->diameter_m;
        });
        for (int r = 0; r < max_r; ++r)
            for (const Cell* c : by_size)
                if (r < cap_of(*c) && !done_.count({c->index, r}))
                    pending_.push_back({c->index, r});
        total_ = static_cast<int>(pending_.size());
        if (root_)
            console_.info(fmt::format(
                "study '{}': {} sweep point(s) x {} size(s), {} realization(s) to run{}",
                study_.study.name, points_.size(), study_.specimen.diameters_mm.size(), total_,
                done_.empty() ? ""
                              : fmt::format(", {} already in {}", done_.size(),
                                            outcome_.results_path.string())));
        // A caller that stops before anything starts keeps the file as it is.
        check_stop(true);
    }

    // 3. The shared, once per study: the mother cube, the particles, a field factor per kernel
    //    and SOF.
    void build() {
        shared_ = total_ > 0 || need_draws_ ? build_shared(study_, points_, net_, console_)
                                            : Shared(points_.size());
        // A stop asked for while the shared was built (a packing takes a minute) is heard here.
        check_stop(total_ > 0);
    }

    // 4. This rank's share and its threads. One rank: every unit, in the pending order.
    //    Several: no share is fixed in advance; each unit, in the pending order, goes to the
    //    first worker of any rank that is free (a counter on rank 0 that every rank fetches
    //    from: take_unit()). Crush lengths vary 2-3x within a cell, which no estimate made
    //    before the crush foresees: on the campaign's crush lengths, 8 ranks reach 0.64 of the
    //    ideal dealt i mod R, 0.71 dealt by estimated cost (d^4) and 0.92 dealt as they free
    //    up (bench/uq/scale_projection.py, docs/scale.md).
    void share_work() {
        dynamic_ = net_.size() > 1;
        if (dynamic_) net_.reset_counter();
        threads_ = options_.threads >= 0 ? options_.threads : study_.monte_carlo.threads;
        if (threads_ <= 0) {
            const int hw = std::max(1u, std::thread::hardware_concurrency());
            threads_ = net_.size() > 1 ? 1 : hw;
        }
        draw_threads_ = threads_;
        threads_ = std::max<std::int64_t>(
            1, std::min<std::int64_t>(threads_, static_cast<std::int64_t>(pending_.size())));
    }

    // 5. Workers crush; rank 0 stores every record as it arrives (durable before the next),
    //    other ranks forward theirs. A failed crush stops the run (the finished ones are kept);
    //    so does the caller's progress hook.
    void crush_and_store() {
        workers_left_ = pending_.empty() ? 0 : static_cast<int>(threads_);
        // The crushes in progress join the progress line on a terminal and, at the console's
        // plain interval, in a log, so that a long crush is not minutes of silence.
        live_ = root_ && console_.level() != Console::Level::quiet;
        cost_total_ = cost_done_ = 0;
        for (const Unit& u : pending_) cost_total_ += crush_cost(u);
        status_.assign(static_cast<std::size_t>(threads_), {});
        last_line_ = fmt::format("[0/{}]", total_);
        std::vector<std::thread> pool;
        if (!pending_.empty())
            for (std::int64_t t = 0; t < threads_; ++t) pool.emplace_back([this] { work(); });
        coordinate();
        for (auto& t : pool) t.join();
        if (!first_error_.empty()) {
            const std::string kept =
                fmt::format("; {} finished realization(s) are kept in {}",
                            store_ ? store_->size() : 0, outcome_.results_path.string());
            if (net_.size() > 1) {
                console_.warn(first_error_ + kept);
                net_.abort(1);
            }
            throw std::runtime_error(first_error_ + kept);
        }
        if (stop_requested_ && stored_ < total_) {  // a request after the last one changes nothing
            record_stopped_time();
            throw RunStopped(
                fmt::format("stopped on request: {} finished realization(s) are kept in {}",
                            store_->size(), outcome_.results_path.string()));
        }
        outcome_.realizations_run = total_;
    }

    // 5b. The control variate's field draws: rank 0, after the crushes (cheap: a field draw
    //     each, no crush), stored in one write.
    void draw_control_fields() {
        if (root_ && !draws_to_do_.empty()) {
            const auto td = Clock::now();
            const auto new_draws =
                draw_fields(study_, cells_, points_, shared_, draws_to_do_, drawn_, draw_threads_);
            store_->append_field_draws(new_draws);
            console_.info(
                fmt::format("field draws for the control variate: {} statistics rows in {:.1f} s",
                            new_draws.size(), seconds_since(td)));
        }
        net_.barrier();
    }

    // 6. Summaries: the fits of each cell, its numerical errors, the run's time.
    StudyOutcome summarize_and_finish() {
        if (root_) {
            outcome_.summaries = summarize(study_, store_->records(), caps_, store_->field_draws());
            add_field_metrics(outcome_.summaries, cells_, shared_, prior_summaries_);
            outcome_.wall_seconds = seconds_since(t0_);
            // The total over every invocation that worked on this file (a resumed run adds its
            // own time); run.wall_seconds is this invocation's.
            outcome_.metrics = {
                {metric::run_wall_seconds.name, outcome_.wall_seconds},
                {metric::run_total_wall_seconds.name,
                 earlier_wall_seconds() + outcome_.wall_seconds},
                {metric::run_realizations_run.name, static_cast<double>(outcome_.realizations_run)},
                {metric::run_realizations_resumed.name,
                 static_cast<double>(outcome_.realizations_resumed)},
                {metric::run_realizations_reused.name,
                 static_cast<double>(outcome_.realizations_reused)},
                {metric::run_ranks.name, static_cast<double>(net_.size())},
                {metric::run_threads_per_rank.name, static_cast<double>(threads_)},
                {"loading.plate_velocity_m_per_s", study_.loading.plate_velocity_m_per_s}};
            store_->write_summaries(outcome_.summaries, outcome_.metrics);
        }
        outcome_.wall_seconds = seconds_since(t0_);
        return outcome_;
    }

  private:
    // The realizations this pass runs of a cell.
    int cap_of(const Cell& c) const {
        const Study& ps = points_[static_cast<std::size_t>(c.grid_point)].study;
        if (caps_.empty() || !is_random(ps)) return realizations_of(ps);
        return caps_[static_cast<std::size_t>(c.index)];
    }

    // study.reuse (rank 0): every crush this pass would run that a listed file holds for a cell
    // of the same identity is copied into this file, as if run here (its wall time is the
    // original's), and counts as done.
    void reuse_crushes() {
        const auto own = std::filesystem::weakly_canonical(outcome_.results_path);
        std::map<std::string, int> cell_of;  // identity -> this study's cell
        for (const auto& c : cells_) {
            const auto& ps = points_[static_cast<std::size_t>(c.grid_point)].study;
            cell_of[crush_identity(
                ps, c.grid_point,
                study_.specimen.diameters_mm[static_cast<std::size_t>(c.size_index)])] = c.index;
        }
        for (const auto& path : study_.reuse_paths()) {
            std::error_code ec;
            if (std::filesystem::weakly_canonical(path, ec) == own)
                throw StudyError(fmt::format(
                    "{}: key 'study.reuse' = \"{}\": that is this study's own results file",
                    study_.source.string(), path.string()));
            if (!std::filesystem::exists(path))
                throw StudyError(fmt::format(
                    "{}: key 'study.reuse' = \"{}\": no such results file (run the study that "
                    "writes it first, or remove it from the list)",
                    study_.source.string(), path.string()));
            ResultsFile other;
            Study theirs;
            try {
                other = ResultsStore::read(path);
                theirs = parse_study(other.study_text, path);
            } catch (const std::exception& e) {
                throw StudyError(fmt::format("{}: key 'study.reuse' = \"{}\": {}",
                                             study_.source.string(), path.string(), e.what()));
            }
            const auto their_points = sweep_points(theirs);
            std::map<int, int> mine_of;  // their cell -> this study's
            for (const auto& c : study_cells(theirs)) {
                const auto& ps = their_points[static_cast<std::size_t>(c.grid_point)].study;
                const auto it = cell_of.find(crush_identity(
                    ps, c.grid_point,
                    theirs.specimen.diameters_mm[static_cast<std::size_t>(c.size_index)]));
                if (it != cell_of.end()) mine_of[c.index] = it->second;
            }
            int copied = 0;
            for (auto r : other.records) {
                const auto it = mine_of.find(r.sweep_point);
                if (it == mine_of.end()) continue;
                const auto& cell = cells_[static_cast<std::size_t>(it->second)];
                if (r.realization >= cap_of(cell) || done_.count({cell.index, r.realization}))
                    continue;
                r.sweep_point = cell.index;
                store_->append(r);
                done_.insert({cell.index, r.realization});
                ++copied;
            }
            reused_ += copied;
            if (copied > 0)
                console_.info(fmt::format("study '{}': {} crush(es) of {} cell(s) taken from {}",
                                          study_.study.name, copied, mine_of.size(),
                                          path.string()));
        }
    }

    // The wall time of the earlier invocations that worked on this file (0 for a new file).
    double earlier_wall_seconds() const {
        return value_of(prior_metrics_, metric::run_total_wall_seconds, 0);
    }

    // A stopped pass writes no summaries, but its wall time joins the file's total, so that a
    // study run in several stopped and resumed invocations still reports what it cost.
    void record_stopped_time() {
        if (!root_ || !store_) return;
        try {
            store_->write_summaries({}, {{metric::run_total_wall_seconds.name,
                                          earlier_wall_seconds() + seconds_since(t0_)},
                                         {metric::run_stopped.name, 1.0}});
        } catch (const std::exception& e) {
            console_.warn(fmt::format("could not record the stopped run's time: {}", e.what()));
        }
    }

    void check_stop(bool applies) {
        if (root_ && applies && options_.progress &&
            !options_.progress(RunProgress{0, total_, nullptr})) {
            record_stopped_time();
            throw RunStopped(
                fmt::format("stopped on request: {} finished realization(s) are kept in {}",
                            done_.size(), outcome_.results_path.string()));
        }
    }

    // The next unit for a worker of this rank, or none when there is no more work (or the run
    // stops). One rank: the next pending unit. Several: the worker asks the coordinator, the
    // one thread that calls MPI, which takes the next unit from the counter shared by all the
    // ranks (grant()).
    std::optional<Unit> take_unit() {
        if (!dynamic_) {
            const std::size_t k = next_.fetch_add(1);
            if (k >= pending_.size()) return std::nullopt;
            return pending_[k];
        }
        std::unique_lock lock(queue_mutex_);
        ++wanting_;
        queue_cv_.notify_one();
        grant_cv_.wait(lock, [&] { return !granted_.empty() || exhausted_ || stop_.load(); });
        --wanting_;
        // after a stop, no new crush: what was granted is not run
        if (granted_.empty() || stop_.load()) return std::nullopt;
        const Unit u = granted_.front();
        granted_.pop_front();
        return u;
    }

    // Coordinator, several ranks, queue_mutex_ held: a unit from the shared counter for each
    // worker that waits for one. The counter runs over pending_, which every rank lists alike.
    void grant() {
        if (stop_.load()) exhausted_ = true;
        while (!exhausted_ && granted_.size() < wanting_) {
            const std::int64_t k = net_.fetch_add(1);
            if (k >= static_cast<std::int64_t>(pending_.size()))
                exhausted_ = true;
            else
                granted_.push_back(pending_[static_cast<std::size_t>(k)]);
        }
        grant_cv_.notify_all();
    }

    // A worker thread: takes units (take_unit()), crushes, queues the encoded record (or
    // the error) for the coordinator. On a terminal, its crush in progress (plate travel,
    // force against its running maximum) joins the progress line, so a long crush is not
    // minutes of silence.
    void work() {
        const std::size_t slot = next_slot_.fetch_add(1);
        while (!stop_.load()) {
            const std::optional<Unit> next = take_unit();
            if (!next) break;
            const Unit u = *next;
            const Cell& cell = cells_[static_cast<std::size_t>(u.cell)];
            std::function<void(double, double, double)> report;
            if (live_ || options_.progress)
                report = [this, slot, u](double ratio, double f, double fmax) {
                    if (abandon_.load()) throw AbandonedCrush{};
                    if (!live_) return;
                    std::lock_guard lock(status_mutex_);
                    status_[slot] =
                        fmt::format("{} r{} at {:.1f} % of d, F/Fmax {:.2f}",
                                    cells_[static_cast<std::size_t>(u.cell)].label, u.realization,
                                    100 * ratio, fmax > 0 ? f / fmax : 0.0);
                };
            std::vector<char> message;
            try {
                const RealizationRecord rec = crush_realization(
                    cell, points_[static_cast<std::size_t>(cell.grid_point)].study, u.realization,
                    shared_, options_, outcome_.results_path, report);
                message = encode(rec);
            } catch (const AbandonedCrush&) {
                continue;  // stopped on request: nothing to store, nothing failed
            } catch (const std::exception& e) {
                message = encode_error(fmt::format("realization {} of '{}' failed: {}",
                                                   u.realization, cell.label, e.what()));
                stop_.store(true);
            }
            {
                std::lock_guard lock(queue_mutex_);
                finished_.push_back(std::move(message));
            }
            queue_cv_.notify_one();
        }
        workers_left_.fetch_sub(1);
        queue_cv_.notify_one();
    }

    // What a crush costs, relative: about d^4 (d^3 balls, and steps that grow with d).
    double crush_cost(const Unit& u) const {
        const double d = cells_[static_cast<std::size_t>(u.cell)].diameter_m * 1e3;
        return d * d * d * d;
    }

    // Elapsed time, rate and ETA of the run so far; the ETA weighs what is left by the cost of
    // its crushes, so that the small particles finished first do not promise too early an end.
    std::string pace() const {
        const double elapsed = seconds_since(t0_);
        const double eta =
            cost_done_ > 0 ? elapsed / cost_done_ * (cost_total_ - cost_done_) : kNaN;
        return fmt::format("elapsed {}, {:.0f}/h, ETA {}", format_duration(elapsed),
                           elapsed > 0 ? 3600.0 * stored_ / elapsed : 0.0, format_duration(eta));
    }

    // Rank 0: finished crushes (or errors) from any rank, stored in one durable write: a
    // coordinator that receives records faster than one sync takes (many ranks, short crushes)
    // commits what has arrived at once instead of falling behind by a sync per record.
    void handle(const std::vector<std::vector<char>>& messages) {
        std::vector<RealizationRecord> batch;
        batch.reserve(messages.size());
        for (const auto& message : messages) {
            if (message.size() >= sizeof(int)) {
                int tag;
                std::memcpy(&tag, message.data(), sizeof(int));
                if (tag == -1) {
                    if (first_error_.empty())
                        first_error_.assign(message.begin() + sizeof(int), message.end());
                    ++stored_;  // counted so the coordinator does not wait for it
                    continue;
                }
            }
            batch.push_back(decode(message));
        }
        store_->append(batch);  // durable before the next are taken (crash-safe resume)
        for (const RealizationRecord& rec : batch) {
            ++stored_;
            cost_done_ += crush_cost(Unit{rec.sweep_point, rec.realization});
            last_line_ =
                fmt::format("[{}/{}] {} r{}: sigma = {:.2f} MPa ({:.1f} s)", stored_, total_,
                            cells_[static_cast<std::size_t>(rec.sweep_point)].label,
                            rec.realization, rec.crushing_strength_mpa, rec.wall_seconds);
            // In a log every stored crush has its line; the crushes in progress fill the gaps.
            console_.progress(last_line_ + "  " + pace(),
                              stored_ == total_ || !console_.is_terminal());
            if (options_.progress && !options_.progress(RunProgress{stored_, total_, &rec})) {
                stop_requested_ = true;  // at once: no worker takes another realization
                stop_.store(true);
                abandon_.store(true);
            }
        }
    }

    // The coordinator (this thread): rank 0 stores what its workers and the other ranks
    // finish; another rank forwards its workers' messages to rank 0.
    void coordinate() {
        bool aborting = false;
        while (true) {
            std::deque<std::vector<char>> batch;
            {
                std::unique_lock lock(queue_mutex_);
                queue_cv_.wait_for(
                    lock, std::chrono::milliseconds(root_ && net_.size() > 1 ? 20 : 500), [&] {
                        // rank 0 of several, its own workers done, waits for the others'
                        // records at the poll's pace rather than spinning
                        return !finished_.empty() ||
                               (workers_left_.load() == 0 && (!root_ || net_.size() == 1)) ||
                               (dynamic_ && !exhausted_ && granted_.size() < wanting_);
                    });
                batch.swap(finished_);
                if (dynamic_) grant();
            }
            if (root_) {
                std::vector<std::vector<char>> arrived(std::make_move_iterator(batch.begin()),
                                                       std::make_move_iterator(batch.end()));
                std::vector<char> incoming;
                while (net_.try_receive(incoming)) arrived.push_back(std::move(incoming));
                if (!arrived.empty()) store(arrived);
            } else {
                for (auto& m : batch) net_.send_to_root(m);
            }
            if (live_ && batch.empty() && stored_ < total_) {
                std::string line = last_line_ + "  " + pace();
                std::lock_guard lock(status_mutex_);
                for (const auto& st : status_)
                    if (!st.empty()) line += " | " + st;
                console_.progress(line);
            }
            if (options_.progress && !stop_requested_ && stored_ < total_ &&
                !options_.progress(RunProgress{stored_, total_, nullptr}))
                stop_requested_ = true;
            if ((!first_error_.empty() || stop_requested_) && !aborting) {
                aborting = true;
                stop_.store(true);
                if (stop_requested_) abandon_.store(true);
            }
            const bool local_done = workers_left_.load() == 0 && [&] {
                std::lock_guard lock(queue_mutex_);
                return finished_.empty();
            }();
            if (!root_ && local_done) break;
            // After an error the other ranks are stopped by the caller (net_.abort): rank 0
            // does not wait for their crushes.
            if (root_ && local_done &&
                (stored_ >= total_ || (aborting && (net_.size() == 1 || !first_error_.empty()))))
                break;
        }
    }

    // handle(), with a failed store (a full disk, an I/O error) made the run's error: no worker
    // takes another realization, those in progress finish and are offered to the store in turn,
    // and the pass ends with the error once the threads have joined (an exception thrown here
    // would leave them running).
    void store(const std::vector<std::vector<char>>& messages) {
        const int before = stored_;
        try {
            handle(messages);
        } catch (const std::exception& e) {
            if (first_error_.empty())
                first_error_ = fmt::format("cannot store a finished realization: {}", e.what());
            // counted, as failed crushes are, so the coordinator does not wait for them
            stored_ = before + static_cast<int>(messages.size());
            stop_.store(true);
        }
    }

    const Clock::time_point t0_ = Clock::now();
    const Study& study_;
    const RunOptions& options_;
    const std::vector<int>& caps_;
    Console quiet_{Console::Level::quiet};
    Console& console_;
    SerialTransport serial_;
    Transport& net_;
    const bool root_;
    const std::string study_text_;
    const std::vector<Cell> cells_;
    const std::vector<SweepPoint> points_;
    StudyOutcome outcome_;

    // 1: what the file holds
    std::optional<ResultsStore> store_;
    std::vector<SweepPointSummary> prior_summaries_;  // an earlier run's numerical errors, kept
    std::vector<NamedValue> prior_metrics_;           // by a rerun that rebuilds no field
    std::set<std::pair<int, int>> done_, drawn_;      // (cell, realization) crushed / drawn
    std::vector<std::pair<int, int>> draws_to_do_;    // (grid point, realization), rank 0
    int reused_ = 0;                                  // of done_, copied from study.reuse
    bool need_draws_ = false;
    // 2-4: what is left, the shared, how the units are dealt
    std::vector<Unit> pending_;
    int total_ = 0;
    Shared shared_{0};
    std::int64_t threads_ = 1, draw_threads_ = 1;
    // 5: the workers and the coordinator
    std::mutex queue_mutex_, status_mutex_;
    std::condition_variable queue_cv_, grant_cv_;
    std::deque<std::vector<char>> finished_;  // encoded records (or errors) of this rank
    // several ranks: units taken from the shared counter for the workers that wait (wanting_),
    // until it runs past pending_ (exhausted_); under queue_mutex_
    bool dynamic_ = false, exhausted_ = false;
    std::deque<Unit> granted_;
    std::size_t wanting_ = 0;
    std::atomic<std::size_t> next_{0}, next_slot_{0};
    std::atomic<bool> stop_{false};
    std::atomic<bool> abandon_{false};  // a stop on request: crushes in progress are abandoned
    std::atomic<int> workers_left_{0};
    bool live_ = false, stop_requested_ = false;
    std::vector<std::string> status_;
    std::string last_line_, first_error_;
    int stored_ = 0;
    double cost_total_ = 0, cost_done_ = 0;  // of this pass's crushes (crush_cost), all ranks
};

}  // namespace

StudyOutcome run_pass(const Study& study, const RunOptions& options, const std::vector<int>& caps) {
    Pass pass(study, options, caps);
    pass.open_store();                   // 1. what the results file already holds
    pass.list_pending();                 // 2. what is left to run
    pass.build();                        // 3. packing, particles, field factors
    pass.share_work();                   // 4. this rank's realizations and threads
    pass.crush_and_store();              // 5. crush, store each record durably
    pass.draw_control_fields();          // 5b. the control variate's cheap field draws
    return pass.summarize_and_finish();  // 6. fits, errors, times into the file
}

}  // namespace rftdem::uq::run_detail

namespace rftdem::uq {

bool describes_same_runs(const std::string& stored_text, const Study& study) {
    return run_detail::same_runs(stored_text, study, to_toml(study));
}

}  // namespace rftdem::uq
