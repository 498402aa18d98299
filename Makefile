# The two quick-start commands (README): `make demo` and `make test`.
# Everything is built with CMake in build/; this file only sequences it.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all deps test-deps build test test-unit test-asan test-tsan fuzz lint format format-check \
	demo bench install clean

all: build

deps:
	@scripts/install-deps.sh build

test-deps:
	@scripts/install-deps.sh test

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo $(CMAKE_FLAGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

# Every quality gate in sequence with a summary at the end (docs/testing.md):
# test-unit, test-asan, test-tsan, fuzz, lint, format-check.
test: test-deps
	@scripts/check-all.sh

# The plain suite: warnings as errors, then ctest.
test-unit: test-deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPB_WERROR=ON $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# The suite under AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/).
test-asan: test-deps
	@JOBS=$(JOBS) scripts/check-asan.sh

# The threaded tests under ThreadSanitizer (build-tsan/).
test-tsan: test-deps
	@JOBS=$(JOBS) scripts/check-tsan.sh

# libFuzzer targets, FUZZ_SECONDS (60) each (build-fuzz/).
fuzz: test-deps
	@JOBS=$(JOBS) scripts/check-fuzz.sh

# cppcheck + clang-tidy (.clang-tidy).
lint: test-deps
	@JOBS=$(JOBS) scripts/check-lint.sh

# clang-format: check, or format every file in place.
format-check:
	@scripts/check-format.sh

format:
	@scripts/check-format.sh --fix

demo: build
	$(BUILD)/tools/paintbake/paintbake demo

bench: build
	@echo "see BENCHMARKS.md for the commands"

install: build
	cmake --install $(BUILD)

clean:
	rm -rf $(BUILD)
