"""The test protocol options of `hem sweep` and `hem calibrate` (`io.protocol` turns them into a
`core.stepped.Protocol`)."""

from __future__ import annotations

import typer

from hem_cli.io.protocol import ProtocolName

ProtocolOption = typer.Option(ProtocolName.settled, "--protocol",
                              help="settled: the state a long test settles to; stepped: a stepped-sine rig test (--dwell, --measure, ...).")
DirectionOption = typer.Option(None, "--direction", help="Stepped: sweep up or down (default up).")
DwellOption = typer.Option(None, "--dwell", help="Stepped: cycles at each step (default 20).")
DwellTimeOption = typer.Option(None, "--dwell-time", help="Stepped: seconds at each step, e.g. 2s (the longer of --dwell and this wins).")
MeasureOption = typer.Option(None, "--measure", help="Stepped: K* over the last M cycles of each dwell (default 5).")
StartOffsetOption = typer.Option(None, "--start-offset", help="Stepped: plate position at the start, a fraction of the gap (default 0).")
