"""
``fuzzy_convert``: move a rule base between our YAML, fuzzylite's FLL and MATLAB's FIS.

Examples::

    fuzzy_convert export quad_control/config/fuzzy_lyapunov.yaml out/ --format fis
        # writes out/roll.fis, out/pitch.fis, out/yaw.fis (one file per system)
    fuzzy_convert export my.yaml out/ --format fll --system roll --resolution 2000
    fuzzy_convert import out/roll.fis out/pitch.fis out/yaw.fll -o imported.yaml
        # one YAML file; system names from the files (Name= / Engine:), e.g. roll, pitch, yaw

The formats, their versions and what is refused: :mod:`quad_control.fuzzy.interchange`.
A YAML file given to ``export`` is any fuzzy-system file; ``import`` writes a file that
``fuzzy_file`` accepts when it holds exactly roll, pitch and yaw with inputs (e, e_dot).
Exit 0 on success, 2 on a bad option or file (one line on stderr, nothing written).
"""

from __future__ import annotations

import os
import sys
from typing import Optional, Sequence

from quad_control.fuzzy import FuzzySystemError, load_fuzzy_systems
from quad_control.fuzzy.interchange import (DEFAULT_RESOLUTION, export_text, FORMATS,
                                            load_interchange_file, systems_to_yaml)
from quad_msgs_util.cli.parser import OneLineErrorParser


def _parser() -> OneLineErrorParser:
    parser = OneLineErrorParser(prog='fuzzy_convert', description=(
        "Convert Mamdani rule bases between this project's YAML, fuzzylite FLL and MATLAB "
        'FIS.'))
    sub = parser.add_subparsers(dest='command', required=True, parser_class=OneLineErrorParser)
    export = sub.add_parser('export', help='YAML -> one FLL or FIS file per system')
    export.add_argument('fuzzy_file', help='fuzzy-system YAML file')
    export.add_argument('out_dir', help='directory for <system>.fll / <system>.fis')
    export.add_argument('--format', choices=sorted(FORMATS), default='fll')
    export.add_argument('--system', action='append', default=None,
                        help='export only this system (repeatable; default: all)')
    export.add_argument('--resolution', type=int, default=DEFAULT_RESOLUTION,
                        help="FLL: resolution of fuzzylite's Centroid (default "
                             f'{DEFAULT_RESOLUTION}; ours is exact)')
    imp = sub.add_parser('import', help='FLL / FIS files -> one YAML file')
    imp.add_argument('files', nargs='+', help='.fll or .fis files, one system each')
    imp.add_argument('-o', '--output', required=True, help='YAML file to write')
    imp.add_argument('--force', action='store_true', help='overwrite an existing output')
    return parser


def _export(args) -> list[str]:
    if not 1 <= args.resolution <= 1_000_000:
        raise ValueError(f'--resolution {args.resolution}: must be in [1, 1000000]')
    systems = load_fuzzy_systems(args.fuzzy_file)
    names = args.system or list(systems)
    for name in names:
        if name not in systems:
            raise ValueError(f'--system {name[:40]!r}: not in the file; allowed: '
                             f'{", ".join(systems)}')
    texts = {name: export_text(systems[name], args.format, args.resolution) for name in names}
    os.makedirs(args.out_dir, exist_ok=True)
    written = []
    for name, text in texts.items():
        path = os.path.join(args.out_dir, name + FORMATS[args.format][0])
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(text)
        written.append(path)
    return written


def _import(args) -> list[str]:
    systems = {}
    for path in args.files:
        system = load_interchange_file(path)
        if system.name in systems:
            raise ValueError(f'{path}: system {system.name!r} given twice')
        systems[system.name] = system
    if os.path.exists(args.output) and not args.force:
        raise ValueError(f'{args.output}: exists (use --force to overwrite)')
    text = systems_to_yaml(systems, 'Imported by fuzzy_convert from ' + ', '.join(
        os.path.basename(p) for p in args.files))
    with open(args.output, 'w', encoding='utf-8') as stream:
        stream.write(text)
    return [args.output]


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point."""
    args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        written = _export(args) if args.command == 'export' else _import(args)
    except (FuzzySystemError, ValueError) as error:
        sys.stderr.write(f'fuzzy_convert: {error}\n')
        return 2
    except OSError as error:
        sys.stderr.write(f'fuzzy_convert: cannot write: {error.strerror or error}\n')
        return 2
    for path in written:
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
