"""tplfd.motion"""
