"""physics/effects"""
