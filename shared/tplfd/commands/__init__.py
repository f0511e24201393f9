"""tplfd.commands"""
