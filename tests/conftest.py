import sys
from pathlib import Path

# reference_model.py lives beside the tests and is shared with benches/.
sys.path.insert(0, str(Path(__file__).parent))
