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

.PHONY: all setup build test test-asan test-slow demo fields bench bench-field clean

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

# The main job on built-in defaults: the five fields and their pictures under data/.
demo: fields
	@echo "demo: outputs in $(DATA)/"

fields: build
	@mkdir -p $(DATA)/fields
	@for f in $(FIELDS); do \
	  $(BIN)/adfield-gen -q -c configs/$$f.toml -o $(DATA)/fields/$$f.h5 || exit 1; \
	  $(PYTHON) scripts/plot-field.py $(DATA)/fields/$$f.h5 -o $(DATA)/fields/$$f.png || exit 1; \
	  echo "fields: $(DATA)/fields/$$f.h5 $(DATA)/fields/$$f.png"; \
	done

bench: bench-field

bench-field: build
	$(PYTHON) bench/field/compare.py $(BUILD)/bench/bench-field

clean:
	rm -rf $(BUILD) $(ASAN)
