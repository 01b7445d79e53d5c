"""Shader sources and their digest (render/programs.py): the files ship with the package, defines
go right after ``#version``, and the digest is the documented hash (part of the cache key)."""

from __future__ import annotations

import hashlib
from importlib import resources

import pytest

from greedy_perspectives.render import programs, renderer
from greedy_perspectives.render.programs import SHADER_FILES, shader_digest, shader_source


def test_every_shader_ships_and_starts_with_its_version_line():
    folder = resources.files("greedy_perspectives.shaders")
    assert sorted(p.name for p in folder.iterdir() if p.name in SHADER_FILES) == sorted(SHADER_FILES)
    for name in SHADER_FILES:
        text = shader_source(name)
        assert text == folder.joinpath(name).read_text() and text.startswith("#version ")


def test_defines_are_inserted_after_the_version_line_only():
    plain = shader_source("actor.vert")
    first, rest = plain.split("\n", 1)
    assert shader_source("actor.vert", ("COLOR", "N 3")) == f"{first}\n#define COLOR\n#define N 3\n{rest}"
    assert shader_source("actor.vert", ()) == plain


def test_digest_hashes_names_and_sources_in_file_order():
    h = hashlib.sha256()
    for name in SHADER_FILES:
        h.update(name.encode() + shader_source(name).encode())
    assert shader_digest() == h.hexdigest() and len(shader_digest()) == 64
    assert renderer.shader_digest is programs.shader_digest and renderer.shader_source is programs.shader_source


def test_unknown_shader_is_an_error():
    with pytest.raises(FileNotFoundError):
        shader_source("nope.frag")
