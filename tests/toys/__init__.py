"""Toy plug-ins a contributor would write (one module each), and the one way the tests register
them: as the contributor's line in the family's PLUGINS, the registry recomputed from it."""
import importlib
import textwrap


def plug_in(monkeypatch, registry, module):
    """`module` appended to registry.PLUGINS and registry.REGISTRY recomputed (registry.by_name),
    as importing the registry module with the new PLUGINS line would; undone after the test."""
    plugins = registry.PLUGINS + (module,)
    monkeypatch.setattr(registry, "PLUGINS", plugins)
    monkeypatch.setattr(registry, "REGISTRY", registry.by_name(plugins))
    return module


def written_module(tmp_path, monkeypatch, name: str, text: str):
    """A toy module written from `text` into tmp_path (on sys.path for this test) and imported."""
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(text))
    monkeypatch.syspath_prepend(str(tmp_path))
    return importlib.import_module(name)
