"""tplfd.bus"""
