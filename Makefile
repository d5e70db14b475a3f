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

.PHONY: suite suite-draws suite-configs all setup build tools test test-asan test-slow test-page test-slurm demo fields models episodes eval figures thesis sweep hifi \
  hifi-graph thesis-model sweep-hifi regress regress-update graph-fields graph-models graph-episodes graph-eval graph-figures \
  bench bench-field bench-episode bench-dqn bench-smoother bench-smoother-scaling bench-gate bench-icp format format-check clean

all: build

setup:
	@bash scripts/setup-deps.sh

$(BUILD)/CMakeCache.txt: | setup
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DADFIELD_WERROR=$(WERROR)

build: setup $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

# Only the six tools (the experiments need no tests or benches built).
# (adfield-tools, tools/CMakeLists.txt: the six as one target, so that an up-to-date build is
# checked in 1 s, not 3.)
tools: setup $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS) --target adfield-tools

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# Tests tagged [slow] stay out of the default run.
test-slow: build
	for t in $(BUILD)/tests/test_*; do $$t "[slow]" || exit 1; done

# The code style (.clang-format, Google's with 120 columns) over every tracked C++ file.
FORMAT_FILES = git ls-files '*.cpp' '*.hpp'
# The two fixed field suites (docs/experiments.md, "Field suites"): drawn again from their seeds.
suite-configs:
	$(PYTHON) scripts/field-suite.py tune --seed 101 -o configs/suite/tune
	$(PYTHON) scripts/field-suite.py test --seed 202 -o configs/suite/test

format-check:
	@bash scripts/setup-deps.sh --format
	@$(FORMAT_FILES) | xargs clang-format --dry-run --Werror && echo "format-check: $$($(FORMAT_FILES) | wc -l) files formatted"

format:
	@bash scripts/setup-deps.sh --format
	$(FORMAT_FILES) | xargs clang-format -i

test-asan: setup
	cmake -S . -B $(ASAN) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DADFIELD_SANITIZE=ON -DADFIELD_WERROR=$(WERROR) \
	  -DADFIELD_BUILD_BENCH=OFF
	cmake --build $(ASAN) -j $(JOBS)
	cd $(ASAN) && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS)

# ---------------------------------------------------------------------------------------------
# The experiment graph (docs/experiments.md): every result is a file made from the files it
# depends on, so `make -j2 thesis` resumes after an interruption and a changed config or model
# reruns only what depends on it. Each stage target builds the tools first, then runs the graph
# in a sub-make (where the tools are plain files) and prints its wall time.
PLANNERS     := dqn dqn-only lawnmower gradient random
RECONS       := smoother insert
TRAIN_FIELDS := field-1 field-2 field-3
STARTS  ?= 30
FIG     := $(DATA)/figures
SUBMAKE := $(MAKE) --no-print-directory
STAGE   := bash scripts/stage.sh

# The model a field's dqn runs use: its own for the training fields, field-3's for the test
# fields (as the source does).
model_of = $(DATA)/models/fast-$(if $(filter $(1),$(TRAIN_FIELDS)),$(1),field-3).h5
cell     = $(DATA)/episodes/$(1)/$(2)/$(3)/metrics.h5
CELLS    := $(foreach r,$(RECONS),$(foreach f,$(FIELDS),$(foreach p,$(PLANNERS),$(call cell,$(r),$(f),$(p))))) \
            $(foreach f,$(FIELDS),$(call cell,known,$(f),dqn))
MODELS   := $(foreach f,$(TRAIN_FIELDS),$(DATA)/models/fast-$(f).h5)
FIELD_H5 := $(foreach f,$(FIELDS),$(DATA)/fields/$(f).h5)
EVAL     := $(DATA)/eval/comparison.csv

STAGES := fields models episodes eval figures
$(STAGES): tools
	+@$(STAGE) $@ $(SUBMAKE) graph-$@
# Everything, stage by stage: the five fields, the three models, 5 fields x 5 planners x 30
# starts with the smoother and with insert plus dqn with the true parameters, the comparison
# table, the figures and their page, and docs/results.md regenerated from them.
# ENGINE=slurm submits the same graph to a Slurm cluster instead (scripts/slurm-submit.py,
# docs/experiments.md "On a Slurm cluster"); the local engine is the default.
ENGINE ?= local
ifeq ($(filter $(ENGINE),local slurm),)
$(error ENGINE=$(ENGINE): local (the default) or slurm)
endif
ifeq ($(ENGINE),slurm)
thesis: tools
	+@$(call slurm_submit,graph-eval graph-figures docs/results.md)
sweep: tools
	+@$(call slurm_submit,graph-eval)
else
thesis: tools
	+@for s in $(STAGES); do $(STAGE) $$s $(SUBMAKE) graph-$$s || exit 1; done
	+@$(STAGE) results $(SUBMAKE) docs/results.md
	@echo "thesis: $(EVAL), $(FIG)/index.html, docs/results.md"
# The former sweep is the episode stage of the graph plus its comparison.
sweep: eval
endif

# The Slurm engine's submitter, given the graph: its fields, models and cells (each with the
# weights file it records and the model it depends on), and the variables every job's make gets.
# SLURM_CONFIG: the resources per kind of job; SLURM_SET: KIND.KEY=VALUE overrides;
# SLURM_FLAGS: --dry-run, --no-wait.
SLURM_CONFIG ?= configs/slurm/defaults.toml
SLURM_SET    ?=
SLURM_FLAGS  ?=
SLURM_VARS   := DATA BUILD PYTHON STARTS SEED FIELDS PLANNERS RECONS TRAIN_FIELDS
slurm_submit = $(PYTHON) scripts/slurm-submit.py --goal "$(1)" --data $(DATA) --bin $(BIN) --starts $(STARTS) \
  --seed $(SEED) --fields "$(FIELDS)" --models "$(MODELS)" --config $(SLURM_CONFIG) \
  --cells "$(foreach c,$(CELLS:$(DATA)/episodes/%/metrics.h5=%),$(c):$(call model_of,$(call cell_field,$(c))):$(call cell_model,$(c)))" \
  $(foreach v,$(SLURM_VARS),--make-var '$(v)=$($(v))') $(foreach s,$(SLURM_SET),--set $(s)) $(SLURM_FLAGS)

graph-fields: $(FIELD_H5) $(FIELD_H5:.h5=.png)
graph-models: $(MODELS) $(MODELS:.h5=-training.png)
graph-episodes: $(CELLS)
graph-eval: $(EVAL)

$(DATA)/fields/%.h5: configs/%.toml $(BIN)/adfield-gen
	@mkdir -p $(@D)
	$(BIN)/adfield-gen -q -c $< -o $@
$(DATA)/fields/%.png: $(DATA)/fields/%.h5 scripts/plot-field.py
	@$(PYTHON) scripts/plot-field.py $< -o $@

# Trainings take turns (TRAIN_LOCK): dqn-train runs two learner lanes that wait on each other,
# and two trainings at once on two cores took the three fast models 123-348 s under make -j2
# against 49 s one after another. The lock is the models directory itself (flock on a directory
# leaves no file among the results). Inside a Slurm job (SLURM_JOB_ID set) each training has its
# own cores and no lock is taken.
TRAIN_LOCK ?= $(if $(SLURM_JOB_ID),,flock $(@D))
$(DATA)/models/fast-%.h5: $(DATA)/fields/%.h5 $(BIN)/dqn-train
	@mkdir -p $(@D)
	$(TRAIN_LOCK) $(BIN)/dqn-train -q -f $< --preset fast -o $@
$(DATA)/models/%-training.png: $(DATA)/models/%.h5 scripts/plot-training.py
	@$(PYTHON) scripts/plot-training.py $(DATA)/models/$*-log.h5 -o $@

# A cell: $(DATA)/episodes/RECON/FIELD/PLANNER/metrics.h5. The dqn planners depend on their
# model, every cell on its field and the two tools it runs.
.SECONDEXPANSION:
cell_recon   = $(word 1,$(subst /, ,$(1)))
cell_field   = $(word 2,$(subst /, ,$(1)))
cell_planner = $(word 3,$(subst /, ,$(1)))
cell_model   = $(if $(filter dqn dqn-only,$(call cell_planner,$(1))),$(call model_of,$(call cell_field,$(1))))
$(DATA)/episodes/%/metrics.h5: $(DATA)/fields/$$(call cell_field,$$*).h5 $$(call cell_model,$$*) \
    $(BIN)/episode-run $(BIN)/recon-eval scripts/run-cell.sh
	@BIN=$(BIN) STARTS=$(STARTS) SEED=$(SEED) MODEL=$(call model_of,$(call cell_field,$*)) \
	  bash scripts/run-cell.sh $(DATA) $(call cell_recon,$*) $(call cell_field,$*) $(call cell_planner,$*)

# The comparison over every cell: Markdown, CSV (the target) and HDF5.
$(EVAL): $(CELLS)
	@mkdir -p $(@D)
	@$(BIN)/recon-eval --table $(foreach c,$(CELLS),$(dir $(c))ep-*.h5) --table-h5 $(DATA)/eval/comparison.h5 \
	  --table-csv $@.tmp.csv > $(DATA)/eval/comparison.md
	@mv $@.tmp.csv $@
	@cat $(DATA)/eval/comparison.md

# Figures (PNG, matplotlib) and the page that shows them, $(FIG)/index.html.
ep = $(DATA)/episodes/$(1)/$(2)/$(3)
FIGURES := $(foreach f,$(FIELDS),$(FIG)/field-$(f).png $(FIG)/episode-$(f)-000.png $(FIG)/episode-$(f)-001.png \
             $(FIG)/recon-$(f).png $(FIG)/band-$(f).png $(FIG)/planners-$(f).png $(FIG)/insert-smoother-$(f).png) \
           $(foreach f,$(TRAIN_FIELDS),$(FIG)/training-$(f).png) $(FIG)/identification.png $(FIG)/calibration.png
graph-figures: $(FIG)/index.html

$(FIG)/field-%.png: $(DATA)/fields/%.png
	@mkdir -p $(@D) && cp $< $@.tmp && mv $@.tmp $@
$(FIG)/training-%.png: $(DATA)/models/fast-%-training.png
	@mkdir -p $(@D) && cp $< $@.tmp && mv $@.tmp $@
$(FIG)/episode-%-000.png: $$(call cell,smoother,$$*,dqn) scripts/plot-episode.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-episode.py $(call ep,smoother,$*,dqn)/ep-000.h5 -o $@
$(FIG)/episode-%-001.png: $$(call cell,smoother,$$*,dqn) scripts/plot-episode.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-episode.py $(call ep,smoother,$*,dqn)/ep-001.h5 -o $@
$(FIG)/recon-%.png: $$(call cell,smoother,$$*,dqn) $$(call cell,insert,$$*,dqn) scripts/plot-recon.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-recon.py $(call ep,insert,$*,dqn)/ep-000.h5 \
	  $(call ep,smoother,$*,dqn)/ep-000.h5 -o $@
$(FIG)/band-%.png: $$(call cell,insert,$$*,dqn) $$(call cell,smoother,$$*,dqn) scripts/plot-errors.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-errors.py --norm --title "$*: dqn, mean and min-max over $(STARTS) starts" \
	  --labels "dqn insert (the source's),dqn smoother" $(filter %.h5,$^) -o $@
$(FIG)/planners-%.png: $$(foreach p,$(PLANNERS),$$(call cell,smoother,$$*,$$(p))) scripts/plot-errors.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-errors.py --norm --no-band --title "$*: every planner, smoother (mean of $(STARTS))" \
	  --labels "$(subst $(space),$(comma),$(PLANNERS))" $(filter %.h5,$^) -o $@
$(FIG)/insert-smoother-%.png: $$(foreach r,$(RECONS),$$(foreach p,$(PLANNERS),$$(call cell,$$(r),$$*,$$(p)))) scripts/plot-errors.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-errors.py --norm --no-band --dash-second-half \
	  --title "$*: smoother (solid) against insert (dashed), mean of $(STARTS)" \
	  --labels "$(subst $(space),$(comma),$(foreach r,$(RECONS),$(addsuffix /$(r),$(PLANNERS))))" $(filter %.h5,$^) -o $@
$(FIG)/identification.png: $(CELLS) scripts/plot-ident.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-ident.py $(DATA)/episodes -o $@
$(FIG)/calibration.png: $(CELLS) scripts/plot-calibration.py
	@mkdir -p $(@D) && $(PYTHON) scripts/plot-calibration.py $(DATA)/episodes -o $@
$(FIG)/index.html: $(FIGURES) $(EVAL) scripts/figures-page.py
	@$(PYTHON) scripts/figures-page.py $(FIG) --table $(DATA)/eval/comparison.md $(notdir $(FIGURES))

# The Slurm engine on a live single-node cluster started here (tests/slurm/check.sh: a small
# sweep through it compared with the local engine, a cancelled and a failed task resubmitted),
# every daemon stopped after; 4-6 minutes. Outside the default run; CI runs it.
test-slurm: tools
	@bash scripts/setup-deps.sh --slurm
	PYTHON=$(PYTHON) BUILD=$(BUILD) WERROR=$(WERROR) bash tests/slurm/check.sh

# The figures page opened in a real headless browser (chromium, installed when missing): every
# image loads, no broken link. A test outside the default run.
test-page:
	bash scripts/check-page.sh $(FIG)/index.html

# docs/results.md is generated from the run's own table and figures, never typed by hand.
docs/results.md: $(EVAL) $(FIG)/index.html $(MODELS) scripts/results-page.py
	$(PYTHON) scripts/results-page.py --data $(DATA) -o $@

# The source's own training, once, outside `thesis` (4 M steps, about 1.5 h on two cores): the
# thesis preset on field-3, resumed from its checkpoint when interrupted; then dqn with it on the
# five fields (30 starts, smoother), tabled beside the fast models' rows in data/eval/thesis-model.md.
THESIS_MODEL := $(DATA)/models/thesis-field-3.h5
THESIS_CELLS := $(foreach f,$(FIELDS),$(DATA)/thesis-model/episodes/smoother/$(f)/dqn/metrics.h5)
thesis-model: tools
	+@$(STAGE) thesis-model $(SUBMAKE) $(DATA)/eval/thesis-model.md
$(THESIS_MODEL): $(DATA)/fields/field-3.h5
	@mkdir -p $(@D)
	$(BIN)/dqn-train -f $< --preset thesis --checkpoint-every 200000 -o $@ \
	  $(if $(wildcard $(DATA)/models/thesis-field-3-ckpt.h5),--resume $(DATA)/models/thesis-field-3-ckpt.h5)
$(DATA)/thesis-model/episodes/smoother/%/dqn/metrics.h5: $(DATA)/fields/%.h5 $(THESIS_MODEL) $(BIN)/episode-run
	@BIN=$(BIN) STARTS=$(STARTS) SEED=$(SEED) MODEL=$(THESIS_MODEL) FIELD_DIR=$(DATA)/fields \
	  bash scripts/run-cell.sh $(DATA)/thesis-model smoother $* dqn
$(DATA)/eval/thesis-model.md: $(THESIS_CELLS) $(foreach f,$(FIELDS),$(call cell,smoother,$(f),dqn))
	@mkdir -p $(@D)
	@{ echo "thesis preset (data/models/thesis-field-3.h5) on every field:"; echo; \
	   $(BIN)/recon-eval --table $(foreach c,$(THESIS_CELLS),$(dir $(c))ep-*.h5); \
	   echo; echo "fast models (the graph's cells):"; echo; \
	   $(BIN)/recon-eval --table $(foreach f,$(FIELDS),$(DATA)/episodes/smoother/$(f)/dqn/ep-*.h5); } > $@.tmp
	@mv $@.tmp $@ && cat $@

comma := ,
space := $(subst ,, )

# ---------------------------------------------------------------------------------------------
# The field suite (docs/experiments.md, "Field suites"): every planner with the smoother on the
# test suite's 20 fields, SUITE_STARTS seeded starts each, and the summary over fields (the
# median, the worst, the share of fields where dqn beats each baseline, the issue's targets).
# The dqn planners run SUITE_MODEL (a name under data/models/): fast-tune (the default), trained
# on the 20 tune fields, or fast-field-3, the one-field model the repository's test fields use.
# The baselines do not depend on the model: run once, shared by every model.
SUITE        ?= test
SUITE_STARTS ?= 10
SUITE_MODEL  ?= fast-tune
SUITE_DATA   := $(DATA)/suite
SUITE_FIELDS := $(sort $(basename $(notdir $(wildcard configs/suite/$(SUITE)/*.toml))))
TUNE_FIELDS  := $(sort $(basename $(notdir $(wildcard configs/suite/tune/*.toml))))
NET_PLANNERS := dqn dqn-only
# A cell of field $(1), planner $(2), the dqn planners with model $(3).
suite_cell    = $(SUITE_DATA)/$(if $(filter $(NET_PLANNERS),$(2)),$(3),baselines)/episodes/smoother/$(1)/$(2)/metrics.h5
suite_cells   = $(foreach f,$(SUITE_FIELDS),$(foreach p,$(PLANNERS),$(call suite_cell,$(f),$(p),$(1))))
SUITE_SUMMARY := $(SUITE_DATA)/$(SUITE_MODEL)/summary-$(SUITE).md
# `make suite-draws`: the same suite with several draws of the model, the fast preset on the tune
# fields with each of SUITE_SEEDS (3 is the preset's own seed: fast-tune; others fast-tune-sN;
# each trains 8 restarts from its seed, so seeds 8 apart share none), and dqn's figures per draw
# beside each other (docs/experiments.md: a figure of dqn is a figure of one trained model).
SUITE_SEEDS  ?= 3 11 21
suite_model_of = $(if $(filter 3,$(1)),fast-tune,fast-tune-s$(1))
SUITE_DRAWS  := $(foreach s,$(SUITE_SEEDS),$(call suite_model_of,$(s)))
SUITE_DRAWS_SUMMARY := $(SUITE_DATA)/draws-$(SUITE).md

suite: tools
	+@$(STAGE) suite $(SUBMAKE) $(SUITE_SUMMARY)
suite-draws: tools
	+@$(STAGE) suite-draws $(SUBMAKE) $(SUITE_DRAWS_SUMMARY)
# The suite's fields, models, cells and summaries are made by chains of pattern rules: kept, not
# removed as intermediate.
.SECONDARY: $(foreach f,$(SUITE_FIELDS) $(TUNE_FIELDS),$(SUITE_DATA)/fields/$(f).h5) \
  $(foreach m,$(sort $(SUITE_MODEL) $(SUITE_DRAWS)),$(DATA)/models/$(m).h5 $(call suite_cells,$(m)) \
  $(SUITE_DATA)/$(m)/summary-$(SUITE).md)

$(SUITE_DATA)/fields/%.h5: configs/suite/test/%.toml $(BIN)/adfield-gen
	@mkdir -p $(@D)
	$(BIN)/adfield-gen -q -c $< -o $@
$(SUITE_DATA)/fields/%.h5: configs/suite/tune/%.toml $(BIN)/adfield-gen
	@mkdir -p $(@D)
	$(BIN)/adfield-gen -q -c $< -o $@
# The model trained on the tune suite: the fast preset over its 20 fields (dqn-train draws a
# field per episode).
$(DATA)/models/fast-tune.h5: $(foreach f,$(TUNE_FIELDS),$(SUITE_DATA)/fields/$(f).h5) $(BIN)/dqn-train
	@mkdir -p $(@D)
	$(TRAIN_LOCK) $(BIN)/dqn-train -q $(foreach f,$(filter %.h5,$^),-f $(f)) --preset fast -o $@
$(DATA)/models/fast-tune-s%.h5: $(foreach f,$(TUNE_FIELDS),$(SUITE_DATA)/fields/$(f).h5) $(BIN)/dqn-train
	@mkdir -p $(@D)
	$(TRAIN_LOCK) $(BIN)/dqn-train -q $(foreach f,$(filter %.h5,$^),-f $(f)) --preset fast --seed $* -o $@

# A suite cell: $(SUITE_DATA)/MODEL-or-baselines/episodes/smoother/FIELD/PLANNER/metrics.h5.
scell_root    = $(word 1,$(subst /, ,$(1)))
scell_field   = $(word 4,$(subst /, ,$(1)))
scell_planner = $(word 5,$(subst /, ,$(1)))
scell_model   = $(if $(filter $(NET_PLANNERS),$(call scell_planner,$(1))),$(DATA)/models/$(call scell_root,$(1)).h5)
$(SUITE_DATA)/%/metrics.h5: $(SUITE_DATA)/fields/$$(call scell_field,$$*).h5 $$(call scell_model,$$*) \
    $(BIN)/episode-run $(BIN)/recon-eval scripts/run-cell.sh
	@BIN=$(BIN) STARTS=$(SUITE_STARTS) SEED=$(SEED) MODEL=$(call scell_model,$*) FIELD_DIR=$(SUITE_DATA)/fields \
	  bash scripts/run-cell.sh $(SUITE_DATA)/$(call scell_root,$*) smoother $(call scell_field,$*) $(call scell_planner,$*)
$(SUITE_DATA)/%/summary-$(SUITE).md: $$(call suite_cells,$$*) scripts/suite-summary.py
	@$(BIN)/recon-eval --table $(foreach c,$(call suite_cells,$*),$(dir $(c))ep-*.h5) \
	  --table-csv $(@:.md=.csv).tmp > $(@:.md=-table.md).tmp && mv $(@:.md=-table.md).tmp $(@:.md=-table.md) \
	  && mv $(@:.md=.csv).tmp $(@:.md=.csv)
	@$(PYTHON) scripts/suite-summary.py $(@:.md=.csv) --configs configs/suite/$(SUITE) --model $* -o $@
	@cat $@
$(SUITE_DRAWS_SUMMARY): $(foreach m,$(SUITE_DRAWS),$(SUITE_DATA)/$(m)/summary-$(SUITE).md) scripts/suite-summary.py
	@$(PYTHON) scripts/suite-summary.py --draws $(foreach m,$(SUITE_DRAWS),$(m)=$(SUITE_DATA)/$(m)/summary-$(SUITE).csv) \
	  --configs configs/suite/$(SUITE) -o $@
	@cat $@


# The main job on built-in defaults, a slice of the graph: the five fields, field-1's model,
# every planner from 30 starts of field-1 with the smoother and dqn with insert, their table and
# figures, and one high-fidelity episode. `make thesis` afterwards reuses all of it.
# The high-fidelity episode (one thread, 8 s) runs in the episodes stage beside the cells, in an
# order that lets two at a time end together (measured 2026-12-24, 30 field-1 starts on one
# thread: lawnmower 26 s, gradient 21 s, dqn-only 22 s, random 24 s, dqn 17 s, insert 1 s; with the
# high fidelity after the cells, as before, the demo took 97 s).
DEMO_ORDER := lawnmower gradient dqn-only random dqn
DEMO_SMOOTHER := $(foreach p,$(DEMO_ORDER),$(call cell,smoother,field-1,$(p)))
DEMO_INSERT   := $(call cell,insert,field-1,dqn)
DEMO_CELLS := $(DEMO_SMOOTHER) $(DEMO_INSERT)
DEMO_RUNS  := $(DEMO_SMOOTHER) $(DATA)/hifi/summary.txt $(DEMO_INSERT)
DEMO_FIGS  := $(FIG)/episode-field-1-000.png $(FIG)/recon-field-1.png $(FIG)/band-field-1.png \
              $(FIG)/planners-field-1.png $(FIG)/training-field-1.png
# A plain `make demo` runs the independent targets of a stage (fields, cells, figures; each
# episode-run on one thread) $(JOBS) at a time; under `make -jN` the jobserver decides instead.
# (Training beside the cells that need no model was tried: dqn-train's threads and the cells
# contended, 2 min 25 s against 2 min 2 s.)
PAR = $(if $(filter -j% j%,$(MAKEFLAGS)),,-j$(JOBS))
demo: tools
	+@$(STAGE) fields $(SUBMAKE) $(PAR) graph-fields
	+@$(STAGE) model $(SUBMAKE) $(DATA)/models/fast-field-1.h5 $(DATA)/models/fast-field-1-training.png
	+@$(STAGE) episodes $(SUBMAKE) $(PAR) $(DEMO_RUNS)
	+@$(STAGE) eval $(SUBMAKE) $(DATA)/eval/demo.md
	+@$(STAGE) figures $(SUBMAKE) $(PAR) $(DEMO_FIGS)
	@echo "demo: $(DATA)/eval/demo.md, figures in $(FIG)/, high fidelity in $(DATA)/hifi/"
$(DATA)/eval/demo.md: $(DEMO_CELLS)
	@mkdir -p $(@D)
	$(BIN)/recon-eval --table $(foreach c,$(DEMO_CELLS),$(dir $(c))ep-*.h5) > $@.tmp && mv $@.tmp $@
	@cat $@

# High fidelity (docs/hifi.md): the full algorithm (dqn) on four simulated differential-drive robots
# in the default arena from one field-1 start, its scan log replayed by icp-localize (errors of ICP
# and of odometry alone in hifi/localization.txt), the same start on the grid beside it, and figures.
HIFI_START ?= 30,40
HIFI_MODEL := $(DATA)/models/fast-field-1.h5
hifi: tools
	+@$(STAGE) hifi $(SUBMAKE) hifi-graph
hifi-graph: $(DATA)/hifi/summary.txt
$(DATA)/hifi/summary.txt: $(DATA)/fields/field-1.h5 $(HIFI_MODEL) $(BIN)/diffdrive-sim $(BIN)/icp-localize
	@mkdir -p $(DATA)/hifi
	$(BIN)/diffdrive-sim -f $(DATA)/fields/field-1.h5 --planner dqn --weights $(HIFI_MODEL) --start $(HIFI_START) \
	  --seed $(SEED) --save-every 50 -o $(DATA)/hifi/dqn.h5 --scan-log $(DATA)/hifi/dqn-scans.h5
	$(BIN)/episode-run -q -f $(DATA)/fields/field-1.h5 --planner dqn --weights $(HIFI_MODEL) --start $(HIFI_START) \
	  --seed $(SEED) --save-every 50 -o $(DATA)/hifi/dqn-grid.h5
	$(BIN)/icp-localize -l $(DATA)/hifi/dqn-scans.h5 -o $(DATA)/hifi/dqn-localized.h5 | tee $(DATA)/hifi/localization.txt
	$(PYTHON) scripts/plot-hifi.py $(DATA)/hifi/dqn.h5 $(DATA)/hifi/dqn-scans.h5 -o $(DATA)/hifi/dqn-robots.png
	$(PYTHON) scripts/plot-episode.py $(DATA)/hifi/dqn.h5 -o $(DATA)/hifi/dqn-episode.png
	$(BIN)/recon-eval $(DATA)/hifi/dqn.h5 $(DATA)/hifi/dqn-grid.h5 > $@.tmp && mv $@.tmp $@
	@cat $@

# The high-fidelity sweep behind docs/hifi.md: dqn and the lawnmower from the same 30 starts of
# field-1 in high fidelity (about 7 minutes on two cores).
sweep-hifi: tools
	+@$(SUBMAKE) $(DATA)/fields/field-1.h5 $(DATA)/models/fast-field-1.h5
	TOOL=diffdrive-sim FIELDS=field-1 PLANNERS="dqn lawnmower" BIN=$(BIN) DATA=$(DATA) STARTS=$(STARTS) SEED=$(SEED) \
	  bash scripts/sweep.sh $(DATA)/sweep/hifi
	TOOL=episode-run FIELDS=field-1 PLANNERS="dqn lawnmower" BIN=$(BIN) DATA=$(DATA) STARTS=$(STARTS) SEED=$(SEED) \
	  bash scripts/sweep.sh $(DATA)/sweep/hifi-grid

# The regression gate (docs/experiments.md): dqn (smoother) and the lawnmower (insert) from 30
# fixed starts on each of the five fields with the committed model, against the committed
# references, and the speed ratios of bench-gate; exit 6 names what regressed.
regress: tools
	cmake --build $(BUILD) -j $(JOBS) --target bench-gate
	BIN=$(BIN) BENCH=$(BUILD)/bench OUT=$(DATA)/regress JOBS=$(JOBS) bash scripts/regress.sh
# The one command that changes the references: rerun the gate and write this run's table and
# ratios to tests/regress/. Commit them on their own, saying why the numbers moved.
regress-update: tools
	cmake --build $(BUILD) -j $(JOBS) --target bench-gate
	BIN=$(BIN) BENCH=$(BUILD)/bench OUT=$(DATA)/regress JOBS=$(JOBS) bash scripts/regress.sh --update

bench: bench-field bench-episode bench-dqn bench-smoother bench-gate bench-icp

# PCL is a bench-only dependency: installed here, not by the default setup.
bench-icp: build
	@bash scripts/setup-deps.sh --bench
	cmake -S . -B $(BUILD) >/dev/null
	cmake --build $(BUILD) -j $(JOBS) --target bench-icp
	$(BUILD)/bench/bench-icp 2000 3

bench-smoother: build
	+@$(SUBMAKE) $(DATA)/fields/field-1.h5 $(DATA)/models/fast-field-1.h5
	$(BUILD)/bench/bench-smoother $(DATA)/fields/field-1.h5 30 $(DATA)/models/fast-field-1.h5

# One lawnmower episode against steps (300, 600, 1200) and grid (100, 200, 400 a side): minutes.
bench-smoother-scaling: build
	$(BUILD)/bench/bench-smoother --scaling

bench-dqn: build
	$(PYTHON) bench/dqn/compare.py $(BUILD)/bench/bench-dqn

bench-episode: build
	+@$(SUBMAKE) $(DATA)/fields/field-1.h5 $(DATA)/models/fast-field-1.h5
	$(BUILD)/bench/bench-episode $(DATA)/fields/field-1.h5 $(DATA)/models/fast-field-1.h5

# The speed ratios the regression gate holds, on their own.
bench-gate: build
	+@$(SUBMAKE) $(DATA)/fields/field-1.h5
	$(BUILD)/bench/bench-gate $(DATA)/fields/field-1.h5 3

bench-field: build
	$(PYTHON) bench/field/compare.py $(BUILD)/bench/bench-field

clean:
	rm -rf $(BUILD) $(ASAN)
