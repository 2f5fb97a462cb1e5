"""`puppet export-csv TAKE OUT.csv [--fps N]`: a take as a table, a column a joint in degrees."""
from __future__ import annotations

NAME = "export-csv"
HELP = "write a take as CSV: time (s) and one column a joint (degrees)"


def register(parser) -> None:
    from puppet.commands._args import export_fps
    from puppet.outputs import add_force_option

    parser.add_argument("take", metavar="TAKE", help="the take file (.take.jsonl)")
    parser.add_argument("out", metavar="OUT.csv", help="the CSV file to write")
    parser.add_argument("--fps", type=export_fps, metavar="N",
                        help="resample at N rows a second (default: one row a sample)")
    add_force_option(parser)


def run(args) -> int:
    from puppet.export.csv import write_csv
    from puppet.outputs import check_output
    from puppet.take_character import load_take, stderr_warner

    check_output(args.out, args.force, [args.take])
    take = load_take(args.take, stderr_warner(NAME), lazy=True)     # read as it is written
    rows = write_csv(take, args.out, args.fps, args.force)
    print(f"puppet {NAME}: wrote {args.out}: {rows} rows, {len(take.joints)} joints")
    return 0
