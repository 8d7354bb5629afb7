"""The defaults of the stop and drag analysis (harness.analysis.braking), in a module of their
own that imports nothing heavy: the command line's parser reads them for its help texts at
start-up, before any verb runs."""
from harness.paper import DYNAMOMETER_STOP

#: default stop: the paper's dynamometer stop, 2 MPa from 50 km/h to rest, here in 3 s
STOP_PRESSURE = DYNAMOMETER_STOP.pressure
STOP_SPEED_KMH = DYNAMOMETER_STOP.speed_kmh
STOP_DURATION = 3.0
#: envelope of the stop and drag analysis: 40 ms windows every 5 ms, slopes over 0.3 s
ENVELOPE_WINDOW = 0.04
ENVELOPE_STEP = 0.005
ENVELOPE_SPAN = 0.3
#: default drag speeds [rpm] (a grid fixed in advance, not derived from the eigenvalues)
DRAG_RPMS = (25.0, 50.0, 75.0, 100.0, 150.0, 200.0, 250.0)
