"""The observing agent (OA): plans where to watch, detects the pointing arm in RGB-D, learns the object."""
