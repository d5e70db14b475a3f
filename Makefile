# adfield experiments: every target does its own setup (Debian packages, CMake build).
BUILD   ?= build
ASAN    ?= build-asan
JOBS    ?= 2
PYTHON  ?= /usr/bin/python3
WERROR  ?= OFF
BIN     := $(BUILD)/tools
DATA    ?= data
FIELDS  := field-1 field-2 field-3 test-field-1 test-field-2
SEED    ?= 1

.PHONY: all setup build test test-asan test-slow demo fields train episodes hifi sweep sweep-hifi models bench bench-field bench-episode bench-dqn bench-smoother bench-icp clean

all: build

setup:
	@bash scripts/setup-deps.sh

$(BUILD)/CMakeCache.txt: | setup
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DADFIELD_WERROR=$(WERROR)

build: setup $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# Tests tagged [slow] stay out of the default run.
test-slow: build
	for t in $(BUILD)/tests/test_*; do $$t "[slow]" || exit 1; done

test-asan: setup
	cmake -S . -B $(ASAN) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DADFIELD_SANITIZE=ON -DADFIELD_WERROR=$(WERROR) \
	  -DADFIELD_BUILD_BENCH=OFF
	cmake --build $(ASAN) -j $(JOBS)
	cd $(ASAN) && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS)

PLANNERS := dqn dqn-only lawnmower gradient random
STARTS  ?= 30

# The main job on built-in defaults: the five fields and their pictures; the DQN trained on
# field-1 with the fast preset; the full algorithm (dqn), dqn-only and the baseline planners from
# 30 random starts of field-1 with the smoother (the default), and dqn with the source's insert
# reconstruction beside it, evaluated, with figures; all under data/.
demo: fields train episodes hifi

train: build fields
	@mkdir -p $(DATA)/dqn
	$(BIN)/dqn-train -f $(DATA)/fields/field-1.h5 --preset fast -o $(DATA)/dqn/fast.h5
	$(PYTHON) scripts/plot-training.py $(DATA)/dqn/fast-log.h5 -o $(DATA)/dqn/fast-training.png
	@echo "demo: outputs in $(DATA)/"

episodes: build fields train
	@for p in $(PLANNERS); do \
	  rm -rf $(DATA)/episodes/$$p && mkdir -p $(DATA)/episodes/$$p || exit 1; \
	  $(BIN)/episode-run -q -f $(DATA)/fields/field-1.h5 --planner $$p --starts $(STARTS) --seed $(SEED) \
	    --weights $(DATA)/dqn/fast.h5 --save-every 50 -o $(DATA)/episodes/$$p/ep.h5 || exit 1; \
	  $(BIN)/recon-eval -q $(DATA)/episodes/$$p/ep-*.h5 --out-h5 $(DATA)/episodes/$$p-metrics.h5 \
	    --out-csv $(DATA)/episodes/$$p-metrics.csv || exit 1; \
	  $(PYTHON) scripts/plot-episode.py $(DATA)/episodes/$$p/ep-000.h5 -o $(DATA)/episodes/$$p-000.png || exit 1; \
	done
	@rm -rf $(DATA)/episodes/dqn-insert && mkdir -p $(DATA)/episodes/dqn-insert
	$(BIN)/episode-run -q -f $(DATA)/fields/field-1.h5 --planner dqn --recon insert --starts $(STARTS) --seed $(SEED) \
	  --weights $(DATA)/dqn/fast.h5 --save-every 50 -o $(DATA)/episodes/dqn-insert/ep.h5
	$(BIN)/recon-eval -q $(DATA)/episodes/dqn-insert/ep-*.h5 --out-h5 $(DATA)/episodes/dqn-insert-metrics.h5
	$(PYTHON) scripts/plot-recon.py $(DATA)/episodes/dqn-insert/ep-000.h5 $(DATA)/episodes/dqn/ep-000.h5 \
	  -o $(DATA)/episodes/dqn-recon-000.png
	@$(PYTHON) scripts/plot-errors.py $(foreach p,$(PLANNERS),$(DATA)/episodes/$(p)-metrics.h5) --norm \
	  -o $(DATA)/episodes/errors.png
	@$(PYTHON) scripts/plot-errors.py $(DATA)/episodes/dqn-insert-metrics.h5 $(DATA)/episodes/dqn-metrics.h5 --norm \
	  -o $(DATA)/episodes/recon-errors.png
	@$(BIN)/recon-eval -q $(foreach p,$(PLANNERS),$(DATA)/episodes/$(p)/ep-*.h5) $(DATA)/episodes/dqn-insert/ep-*.h5 \
	  | tee $(DATA)/episodes/summary.txt
	@echo "episodes: $(DATA)/episodes/ (episode files, metrics, errors.png, recon-errors.png, summary.txt)"

# High fidelity (docs/hifi.md): the full algorithm (dqn) on four simulated differential-drive robots
# in the default arena from one field-1 start, its scan log replayed by icp-localize (errors of ICP
# and of odometry alone in hifi/localization.txt), the same start on the grid beside it, and figures.
HIFI_START ?= 30,40
hifi: build fields train
	@mkdir -p $(DATA)/hifi
	$(BIN)/diffdrive-sim -f $(DATA)/fields/field-1.h5 --planner dqn --weights $(DATA)/dqn/fast.h5 --start $(HIFI_START) \
	  --seed $(SEED) --save-every 50 -o $(DATA)/hifi/dqn.h5 --scan-log $(DATA)/hifi/dqn-scans.h5
	$(BIN)/episode-run -q -f $(DATA)/fields/field-1.h5 --planner dqn --weights $(DATA)/dqn/fast.h5 --start $(HIFI_START) \
	  --seed $(SEED) --save-every 50 -o $(DATA)/hifi/dqn-grid.h5
	$(BIN)/icp-localize -l $(DATA)/hifi/dqn-scans.h5 -o $(DATA)/hifi/dqn-localized.h5 | tee $(DATA)/hifi/localization.txt
	$(BIN)/recon-eval $(DATA)/hifi/dqn.h5 $(DATA)/hifi/dqn-grid.h5 | tee $(DATA)/hifi/summary.txt
	$(PYTHON) scripts/plot-hifi.py $(DATA)/hifi/dqn.h5 $(DATA)/hifi/dqn-scans.h5 -o $(DATA)/hifi/dqn-robots.png
	$(PYTHON) scripts/plot-episode.py $(DATA)/hifi/dqn.h5 -o $(DATA)/hifi/dqn-episode.png
	@echo "hifi: $(DATA)/hifi/ (episode, scan log, localisation, dqn-robots.png, dqn-episode.png)"

# The quality sweep behind docs/estimation.md: fast models for fields 1-3, every planner from 30
# starts on each of the five fields (the test fields with the field-3 model), with the
# identification each trajectory allows and with the true parameters; summaries under data/sweep/.
models: build fields
	@for f in field-1 field-2 field-3; do \
	  test -f $(DATA)/dqn/fast-$$f.h5 || $(BIN)/dqn-train -q -f $(DATA)/fields/$$f.h5 --preset fast -o $(DATA)/dqn/fast-$$f.h5 || exit 1; \
	done

sweep: build fields models
	BIN=$(BIN) DATA=$(DATA) STARTS=$(STARTS) SEED=$(SEED) bash scripts/sweep.sh $(DATA)/sweep/smoother
	BIN=$(BIN) DATA=$(DATA) STARTS=$(STARTS) SEED=$(SEED) bash scripts/sweep.sh $(DATA)/sweep/insert --recon insert
	BIN=$(BIN) DATA=$(DATA) STARTS=$(STARTS) SEED=$(SEED) bash scripts/sweep.sh $(DATA)/sweep/insert-known-params --recon insert --known-params
	@echo "sweep: summaries in $(DATA)/sweep/*/*/summary.txt"

# The high-fidelity sweep behind docs/hifi.md: dqn and the lawnmower from the same 30 starts of
# field-1 in high fidelity (about 7 minutes on two cores).
sweep-hifi: build fields models
	TOOL=diffdrive-sim FIELDS=field-1 PLANNERS="dqn lawnmower" BIN=$(BIN) DATA=$(DATA) STARTS=$(STARTS) SEED=$(SEED) \
	  bash scripts/sweep.sh $(DATA)/sweep/hifi
	TOOL=episode-run FIELDS=field-1 PLANNERS="dqn lawnmower" BIN=$(BIN) DATA=$(DATA) STARTS=$(STARTS) SEED=$(SEED) \
	  bash scripts/sweep.sh $(DATA)/sweep/hifi-grid

fields: build
	@mkdir -p $(DATA)/fields
	@for f in $(FIELDS); do \
	  $(BIN)/adfield-gen -q -c configs/$$f.toml -o $(DATA)/fields/$$f.h5 || exit 1; \
	  $(PYTHON) scripts/plot-field.py $(DATA)/fields/$$f.h5 -o $(DATA)/fields/$$f.png || exit 1; \
	  echo "fields: $(DATA)/fields/$$f.h5 $(DATA)/fields/$$f.png"; \
	done

bench: bench-field bench-episode bench-dqn bench-smoother bench-icp

# PCL is a bench-only dependency: installed here, not by the default setup.
bench-icp: build
	@bash scripts/setup-deps.sh --bench
	cmake -S . -B $(BUILD) >/dev/null
	cmake --build $(BUILD) -j $(JOBS) --target bench-icp
	$(BUILD)/bench/bench-icp 2000 3

bench-smoother: build fields train
	$(BUILD)/bench/bench-smoother $(DATA)/fields/field-1.h5 30 $(DATA)/dqn/fast.h5

bench-dqn: build
	$(PYTHON) bench/dqn/compare.py $(BUILD)/bench/bench-dqn

bench-episode: build fields train
	$(BUILD)/bench/bench-episode $(DATA)/fields/field-1.h5 $(DATA)/dqn/fast.h5

bench-field: build
	$(PYTHON) bench/field/compare.py $(BUILD)/bench/bench-field

clean:
	rm -rf $(BUILD) $(ASAN)
