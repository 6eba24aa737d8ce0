"""dexmani_warp.objects"""
