"""Docstring examples run as written: the Python API's (:mod:`brainprog.api`) and every other module's."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import numpy as np

import brainprog
import brainprog.api
import brainprog.paths


def test_every_public_function_documents_and_runs_its_example(tmp_path):
    for name in brainprog.API:
        function = getattr(brainprog.api, name)
        for section in ("Parameters", "Returns", "Raises", "Examples"):
            assert section in (function.__doc__ or ""), f"{name} lacks a {section} section"
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    globs = {"brainprog": brainprog, "np": np, "tmp": tmp_path}
    tests = [t for t in finder.find(brainprog.api, globs=globs) if t.examples]
    assert {t.name.rsplit(".", 1)[-1] for t in tests} == set(brainprog.API)
    for test in tests:
        runner.run(test)
    assert runner.failures == 0


def test_every_other_module_s_examples_run():
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    names = [m.name for m in pkgutil.walk_packages(brainprog.__path__, "brainprog.")]
    skipped = {"brainprog.api", "brainprog.__main__"}
    tests = [
        test
        for name in names
        if name not in skipped
        for test in finder.find(importlib.import_module(name))
        if test.examples
    ]
    assert tests, "no module outside the API has an example"
    for test in tests:
        runner.run(test)
    assert runner.failures == 0


def test_help_lists_the_functions_and_the_package_is_typed():
    assert all(name in brainprog.__doc__ for name in brainprog.API)
    assert all(name in dir(brainprog) for name in brainprog.API)
    assert (brainprog.paths.package_dir() / "py.typed").is_file()


def test_arrays_that_are_not_uint8_rgb_are_refused_in_one_line():
    for bad, message in (
        (np.zeros((48, 64), np.uint8), "expected an H x W x 3 RGB array"),
        (np.zeros((48, 64, 3), np.float32), "expected uint8 pixels"),
        (np.zeros((4, 64, 3), np.uint8), "smaller than 8 pixels"),
    ):
        try:
            brainprog.detect(bad)
        except brainprog.errors.BrainprogError as exc:
            assert message in str(exc) and "\n" not in str(exc)
        else:
            raise AssertionError(f"{bad.shape} {bad.dtype} was accepted")
