"""`birod validate` (what `birod solve` accepts, without solving) and `birod new` (a commented
scene template). Neither imports scipy or matplotlib (issue 26, tests/test_imports_on_demand.py)."""
from __future__ import annotations

import sys

from ..cli_common import EXIT_BAD_INPUT, EXIT_OK, load_args_scenes as _load, reporter_of
from ..design.spec import parse_design
from ..errors import hint_suffix
from ..models import registry
from ..templates import template_text

__all__ = ["cmd_validate", "cmd_new"]


def cmd_validate(args) -> int:
    """The schema and the model's scene checks (at load), then the checks that need the built
    model (ModelSpec.built_checks): exactly what `birod solve` accepts; a design: block's own
    keys too (design/spec.py; its terms' quantities are checked by `birod design`)."""
    scenes = _load(args)
    for sc in scenes:
        spec = registry.spec(sc.model)
        spec.check_built(sc, spec.model(sc))
        if sc.data.get("design"):
            parse_design(sc)
        reporter_of(args).say(f"{sc.source}: scene {sc.name!r} (model {sc.model}) is valid")
    return EXIT_OK


def cmd_new(args) -> int:
    if args.model not in registry.names():  # the registry's models (the parser declares no names)
        print(f"birod: new: model: expected one of {', '.join(registry.names())}, found {args.model!r}"
              + hint_suffix(args.model, registry.names()), file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        text = template_text(args.model, args.example)
    except ValueError as exc:
        print(f"birod: new: --example: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    sys.stdout.write(text)
    return EXIT_OK
