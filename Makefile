# The two commands of the README. Both install what is missing (scripts/setup), configure and
# build into build/, then run the demo or every test; the tests end with a short run of each
# fuzz target, built with clang into build-fuzz/ (docs/FUZZING.md).
BUILD_DIR ?= build
FUZZ_BUILD_DIR ?= build-fuzz
FUZZ_SECONDS ?= 20
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: demo test setup build fuzz container-test

demo: build
	./scripts/demo $(BUILD_DIR)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j$(JOBS)
	$(MAKE) fuzz

# Each fuzz target for FUZZ_SECONDS from its seed corpus, one after another (ctest fails on a
# crash, a leak, a hang or an invariant the target checks).
fuzz: setup
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD_DIR) -G Ninja -DP2A_FUZZ=ON \
	  -DP2A_FUZZ_SECONDS=$(FUZZ_SECONDS)
	cmake --build $(FUZZ_BUILD_DIR) -j$(JOBS)
	cd $(FUZZ_BUILD_DIR) && ctest --output-on-failure

setup:
	./scripts/setup

build: setup
	cmake -S . -B $(BUILD_DIR) -G Ninja $(CMAKE_FLAGS)
	cmake --build $(BUILD_DIR) -j$(JOBS)

# The container images and the test deployment end to end with rootful podman (not part of
# `make test`: its build stage compiles the project in a container; README gives the time).
container-test:
	./scripts/container-test
