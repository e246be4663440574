"""Runs the shared GPy peer (../shared/peer/gplvm_peer.py) with the given arguments, so the
Rust tests can call it through the same Python as the other cross-checks."""
import os, runpy, sys

peer = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', '..', 'shared', 'peer', 'gplvm_peer.py')
peer = os.environ.get('MOTION_ATLAS_GPLVM_PEER', peer)
sys.argv = [peer] + sys.argv[1:]
sys.path.insert(0, os.path.dirname(peer))
runpy.run_path(peer, run_name='__main__')
