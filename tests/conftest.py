import sys
from pathlib import Path

# The DH reference model and other helpers live beside the tests.
sys.path.insert(0, str(Path(__file__).parent))
