# AvantSatie — the two Quick start commands are `make run` and `make test`; both set up .venv themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export PYGAME_HIDE_SUPPORT_PROMPT := 1

.PHONY: install lock run test bench lint check screens clean

# The dependencies' bytecode is compiled after pip, on every core, without their own test suites (a third
# of their source, never imported): pip compiles all of it on one.
$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet --no-compile -c constraints.txt -e '.[test,study]'
	$(BIN)/python -m compileall -q -j 0 -x '/tests?/' $(VENV)/lib > /dev/null
	touch $(STAMP)

install: $(STAMP) ## create .venv and install the package with its test and study extras

# constraints.txt pins every dependency to the versions CI tested; `make lock` re-resolves them from the
# lower bounds in pyproject.toml in a fresh venv (then run `make test` and commit constraints.txt).
lock:
	rm -rf .lock-venv && $(PYTHON) -m venv .lock-venv
	.lock-venv/bin/pip install --quiet --upgrade pip
	.lock-venv/bin/pip install --quiet -e '.[test,study]'
	{ echo "# Versions CI tested (make lock). pip install -c constraints.txt -e '.[test,study]'"; \
	  .lock-venv/bin/pip freeze --exclude-editable | grep -iv '^avantsatie'; } > constraints.txt
	rm -rf .lock-venv

# A window where there is a display; otherwise the whole game headless, autoplayed to the end.
run: $(STAMP)
	@if [ -n "$$DISPLAY$$WAYLAND_DISPLAY" ]; then \
		$(BIN)/python -m avantsatie run --sim; \
	else \
		echo "no display: a whole game, headless, played by a simulated player who reads the robot's hints (10x speed)"; \
		SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(BIN)/python -m avantsatie run --sim --headless \
			--autoplay hints --speed 10; \
	fi

# Six workers on two cores: many tests spend their time waiting on games that run in real time, so two
# workers leave the cores idle. Measured on this 2-core machine beside two CPU-bound processes, from a fresh
# clone (an earlier build, both installed with --no-compile): 600 s with -n 6, 613 s with -n 4.
# Bytecode caches (gitignored) are written even where PYTHONDONTWRITEBYTECODE is set (Python reads an
# empty value as unset): the suite starts the program in dozens of subprocesses, each of which would
# otherwise compile the package from source again.
# mypy runs beside the tests (it is one process; the tests' six keep the cores busy): its report follows
# theirs, and either failing fails the target. First one collection of the tests writes their
# assert-rewritten bytecode (and the pytest plugins'), which the six workers of a fresh clone would
# otherwise each write again (6 CPU s apiece).
test: export PYTHONDONTWRITEBYTECODE :=
test: $(STAMP)
	@echo "mypy (its report after the tests'), then pytest -n 6"
	@$(BIN)/python -m mypy > $(VENV)/mypy.log 2>&1 & typing=$$!; \
	$(BIN)/python -m pytest -q --collect-only > /dev/null 2>&1; \
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(BIN)/python -m pytest -q -n 6 --dist worksteal; tested=$$?; \
	wait $$typing; typed=$$?; echo "mypy:"; cat $(VENV)/mypy.log; \
	[ $$tested -eq 0 ] && [ $$typed -eq 0 ]

bench: $(STAMP)
	@for b in benchmarks/*.py; do echo "== $$b"; SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(BIN)/python $$b || exit 1; done

lint: $(STAMP)
	$(BIN)/ruff check avantsatie tests benchmarks
	$(BIN)/ruff format --check avantsatie tests benchmarks

check: $(STAMP)
	$(BIN)/python -m avantsatie check

screens: $(STAMP)
	SDL_VIDEODRIVER=dummy $(BIN)/python -m avantsatie screens --out screens-out

clean:
	rm -rf $(VENV) .pytest_cache sessions screens-out
