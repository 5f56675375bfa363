# Kiln: `make run` and `make test` do all their own set-up and can be run again at will.

CARGO ?= cargo
LUT := target/release/lut
OUT := out
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
# Mesa's device-select layer prints a harmless warning without this.
export NODEVICE_SELECT := 1

.PHONY: all build run test docs-test lint rust-test reference bench report clean gpu-driver web-ui-test chromium node imagemagick

all: build

build:
	$(CARGO) build --release --workspace

# The live server: installs lavapipe when there is no Vulkan adapter, builds in release, and
# serves the default scene with the uncharted2-blog LUT on http://127.0.0.1:8080/, rendering the
# scene when the camera moves (a new LUT re-runs only the LUT pass).
run: gpu-driver build
	target/release/kiln serve --render on-change

# Every test: the documentation's links, formatting, lints, the Rust tests (release build, shared
# with the reference checks; the renderer's on lavapipe; the README's example as a doctest), then
# the reference checks against OpenColorIO and colour-science in a pinned venv.
test: docs-test lint rust-test reference web-ui-test

# Every relative link and #anchor in README.md, docs/, fuzz/README.md and tests/reference/README.md.
docs-test:
	python3 tests/docs/check_links.py

# No import cycle between modules and no function over 120 lines (tests/structure/check.py), then
# formatting and lints.
lint:
	python3 tests/structure/check.py
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets -- -D warnings

rust-test: gpu-driver
	$(CARGO) test --release --workspace

# The renderer's tests run on a real adapter: Mesa's lavapipe (software Vulkan) when there is no GPU.
gpu-driver:
	@ls /usr/share/vulkan/icd.d/lvp_icd.*.json /usr/share/glvnd/egl_vendor.d/50_mesa.json >/dev/null 2>&1 || { \
		echo "installing mesa-vulkan-drivers (lavapipe) and Mesa's EGL/GL (llvmpipe, the GL fallback)"; \
		$(SUDO) apt-get update -q && \
		$(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q mesa-vulkan-drivers libegl1 libegl-mesa0 libgl1-mesa-dri; }

# The web UI in a real browser: Debian's chromium, headless, driven by the pinned playwright-core
# (web-ui/package-lock.json) against real `kiln serve` instances on free ports. Screenshots and the
# input-to-paint latency go to out/web-ui/.
web-ui-test: build gpu-driver chromium node
	@cd web-ui && { [ node_modules/.package-lock.json -nt package-lock.json ] || npm ci --no-audit --no-fund; }
	cd web-ui && timeout 600 node --test --test-concurrency=1 tests/

chromium:
	@[ -x /usr/bin/chromium ] || { \
		echo "installing chromium"; \
		$(SUDO) apt-get update -q && \
		$(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; }

node:
	@command -v node >/dev/null && command -v npm >/dev/null || { \
		echo "installing nodejs and npm"; \
		$(SUDO) apt-get update -q && \
		$(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q nodejs npm; }
	@node -e 'process.exit(+process.versions.node.split(".")[0] >= 20 ? 0 : 1)' || { \
		echo "playwright-core needs Node.js 20 or newer; this is $$(node --version)"; exit 1; }

reference: build imagemagick
	tests/reference/run.sh

# ImageMagick 6 is the reference for Hald CLUTs (its `hald:` identity and `-hald-clut`).
imagemagick:
	@[ -x /usr/bin/convert-im6.q16 ] || { \
		echo "installing imagemagick"; \
		$(SUDO) apt-get update -q && \
		$(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends imagemagick; }

# Benchmarks (not tests): Kiln beside OpenColorIO in one run, the renderer's frame and pass
# times, and the error/run-time report. The server's: cargo bench -p server (see the README).
bench: build gpu-driver
	tests/reference/setup.sh
	tests/reference/.venv/bin/python tests/reference/bench_vs_ocio.py
	$(CARGO) bench -p renderer --bench frame

report: build
	$(LUT) report --out $(OUT)/report

clean:
	$(CARGO) clean
	rm -rf $(OUT) tests/reference/.venv
