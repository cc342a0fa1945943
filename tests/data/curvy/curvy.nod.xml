<nodes>
    <node id="a" x="0" y="0"/>
    <node id="b" x="80" y="0"/>
    <node id="c" x="380" y="250"/>
    <node id="d" x="380" y="500"/>
</nodes>
