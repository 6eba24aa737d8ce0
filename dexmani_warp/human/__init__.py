"""dexmani_warp.human"""
